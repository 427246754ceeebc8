"""The ROS 2 bridge's topics and their types (dicontrol/ros2/bridge.py), their DDS type names, and the key
expressions of their samples (for the secure profile's access rules): plain names only, so that importing
this costs nothing and the secure profile needs nothing of the bridge."""

from __future__ import annotations

JOINT_STATE = "sensor_msgs/msg/JointState"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
WRENCH_STAMPED = "geometry_msgs/msg/WrenchStamped"

OUT = {"joint_states": JOINT_STATE, "/tf": TF_MESSAGE, "ee_pose": POSE_STAMPED, "external_wrench": WRENCH_STAMPED}
IN = {"wrench": WRENCH_STAMPED, "equilibrium_pose": POSE_STAMPED}
LIVELINESS = "@ros2_lv/**"  # rmw_zenoh's node and endpoint tokens


def bridge_node_name(arm: str) -> str:
    """The ROS 2 node name of arm ``arm``'s bridge: ``dic_<arm>``, with '-' as '_' (ROS names allow no '-')."""
    return f"dic_{arm}".replace("-", "_")


def node_tokens(node: str) -> list[str]:
    """Key expressions of rmw_zenoh's liveliness tokens of the node named ``node`` and of its topics, in any
    domain, session, enclave and namespace: ``@ros2_lv/<domain>/<zid>/<nid>/<eid>/<kind>/<enclave>/<namespace>/
    <node>[/<topic>/<type>/<hash>/<qos>]`` (each of those one key chunk, rmw_zenoh mangling '/' as '%')."""
    return [f"@ros2_lv/*/*/*/*/*/*/*/{node}", f"@ros2_lv/*/*/*/*/*/*/*/{node}/**"]


def dds_type(ros_type: str) -> str:
    """``sensor_msgs/msg/JointState`` -> ``sensor_msgs::msg::dds_::JointState_`` (as rmw_zenoh's keys carry it)."""
    parts = ros_type.split("/")
    if len(parts) != 3 or parts[1] != "msg" or not all(parts):
        raise ValueError(f"{ros_type!r} is not a message type name (pkg/msg/Name)")
    return f"{parts[0]}::msg::dds_::{parts[2]}_"


def sample_keys(topics: dict[str, str]) -> list[str]:
    """Key expressions matching the samples of ``topics`` (short name -> type) on any ROS domain, in any
    namespace, of any type hash: ``*/**/<topic>/<pkg>::msg::dds_::<Name>_/*``."""
    return [f"*/**/{short.strip('/')}/{dds_type(ros_type)}/*" for short, ros_type in topics.items()]
