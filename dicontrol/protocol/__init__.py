"""The wire protocol: the messages and their encoding (wire), the key expressions (keys), the
readable view of a message for people and tools (wire_view), and the ROS 2 topics the bridge maps."""
