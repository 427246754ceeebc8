"""The ROS 2 bridge's topics and their types, and the key expressions of their samples (for the secure
profile's access rules): plain names only, so that importing this costs nothing."""

from __future__ import annotations

from dicontrol.ros2.rmw_zenoh import dds_type

JOINT_STATE = "sensor_msgs/msg/JointState"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"

OUT = {"joint_states": JOINT_STATE, "/tf": TF_MESSAGE, "ee_pose": POSE_STAMPED, "external_wrench": WRENCH_STAMPED}
IN = {"wrench": WRENCH_STAMPED, "equilibrium_pose": POSE_STAMPED}
LIVELINESS = "@ros2_lv/**"  # rmw_zenoh's node and endpoint tokens


def sample_keys(topics: dict[str, str]) -> list[str]:
    """Key expressions matching the samples of ``topics`` (short name -> type) on any ROS domain, in any
    namespace, of any type hash: ``*/**/<topic>/<pkg>::msg::dds_::<Name>_/*``."""
    return [f"*/**/{short.strip('/')}/{dds_type(ros_type)}/*" for short, ros_type in topics.items()]
