"""The arm as ROS 2 sees it through rmw_zenoh: `dic ros2-bridge`, a part of its own beside the control path."""
