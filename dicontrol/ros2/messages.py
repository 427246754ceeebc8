"""dic's data as ROS 2 messages and back, CDR-encoded by rosbags (its Jazzy type store: the same type
hashes as the distribution's). Units are ROS's and dic's alike: m, rad, N, N m, s."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from dicontrol.protocol.ros2_topics import JOINT_STATE, POSE_STAMPED, TF_MESSAGE, WRENCH_STAMPED
from dicontrol.recording.scene import Transform

WORLD_FRAMES = ("world", "")  # the frames an incoming wrench may be in (dic applies it in the world frame)


@functools.cache
def typestore() -> Any:
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def type_hash(ros_type: str) -> str:
    """The type's RIHS01 hash, as `ros2 topic info -v` prints it."""
    return str(typestore().hash_rihs01(ros_type))


def _header(t: float, frame: str) -> Any:
    ts = typestore().types
    sec = int(math.floor(t))
    return ts["std_msgs/msg/Header"](
        stamp=ts["builtin_interfaces/msg/Time"](sec=sec, nanosec=min(999_999_999, int(round((t - sec) * 1e9)))),
        frame_id=frame,
    )


def _serialize(msg: Any, ros_type: str) -> bytes:
    return bytes(typestore().serialize_cdr(msg, ros_type))


def joint_state(
    t: float, names: Sequence[str], q: Sequence[float], dq: Sequence[float], effort: Sequence[float]
) -> bytes:
    """A sensor_msgs/JointState at time t [s]: angles [rad], velocities [rad/s], efforts [N m]."""
    msg = typestore().types[JOINT_STATE](
        header=_header(t, ""),
        name=list(names),
        position=np.array(q, dtype=float),
        velocity=np.array(dq, dtype=float),
        effort=np.array(effort, dtype=float),
    )
    return _serialize(msg, JOINT_STATE)


def _transform(tf: Transform) -> Any:
    ts = typestore().types
    w, x, y, z = tf.rotation
    return ts["geometry_msgs/msg/Transform"](
        translation=ts["geometry_msgs/msg/Vector3"](x=tf.translation[0], y=tf.translation[1], z=tf.translation[2]),
        rotation=ts["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
    )


def tf_message(t: float, transforms: Sequence[Transform]) -> bytes:
    """A tf2_msgs/TFMessage: each transform as a geometry_msgs/TransformStamped at time t [s]."""
    ts = typestore().types
    stamped = [
        ts["geometry_msgs/msg/TransformStamped"](
            header=_header(t, tf.parent), child_frame_id=tf.child, transform=_transform(tf)
        )
        for tf in transforms
    ]
    return _serialize(ts[TF_MESSAGE](transforms=stamped), TF_MESSAGE)


def pose_stamped(t: float, frame: str, position: Sequence[float], quat_wxyz: Sequence[float]) -> bytes:
    """A geometry_msgs/PoseStamped: position [m], orientation [w, x, y, z] in ``frame``."""
    ts = typestore().types
    w, x, y, z = (float(v) for v in quat_wxyz)
    pose = ts["geometry_msgs/msg/Pose"](
        position=ts["geometry_msgs/msg/Point"](x=float(position[0]), y=float(position[1]), z=float(position[2])),
        orientation=ts["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
    )
    return _serialize(ts[POSE_STAMPED](header=_header(t, frame), pose=pose), POSE_STAMPED)


def wrench_stamped(t: float, frame: str, force: Sequence[float], torque: Sequence[float]) -> bytes:
    """A geometry_msgs/WrenchStamped: force [N], torque [N m] in ``frame``."""
    ts = typestore().types
    vec = ts["geometry_msgs/msg/Vector3"]
    msg = ts[WRENCH_STAMPED](
        header=_header(t, frame),
        wrench=ts["geometry_msgs/msg/Wrench"](
            force=vec(x=force[0], y=force[1], z=force[2]), torque=vec(x=torque[0], y=torque[1], z=torque[2])
        ),
    )
    return _serialize(msg, WRENCH_STAMPED)


def _in_world(payload: bytes, ros_type: str, what: str, why: str) -> Any:
    """A stamped message of ``ros_type`` decoded from CDR; ValueError with the reason for one that does not
    decode or whose header is not in the world frame."""
    try:
        msg = typestore().deserialize_cdr(payload, ros_type)
    except Exception as exc:  # rosbags raises several types on malformed CDR
        raise ValueError(f"not a CDR {ros_type} ({type(exc).__name__}: {exc})") from None
    if msg.header.frame_id not in WORLD_FRAMES:
        raise ValueError(f"{what} is in frame {msg.header.frame_id!r}: {why} ('world' or '')")
    return msg


def parse_wrench(
    payload: bytes, max_force_n: float, max_torque_nm: float
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """(force [N], torque [N m]) of a WrenchStamped in the world frame; ValueError with the reason for one that
    does not decode, is in another frame, is not finite or is beyond the bounds."""
    msg = _in_world(payload, WRENCH_STAMPED, "the wrench", "dic applies it at the end effector in the world frame")
    f, tq = msg.wrench.force, msg.wrench.torque
    force, torque = (f.x, f.y, f.z), (tq.x, tq.y, tq.z)
    if not all(math.isfinite(v) for v in force + torque):
        raise ValueError(f"the wrench is not finite: force {force}, torque {torque}")
    if max(abs(v) for v in force) > max_force_n or max(abs(v) for v in torque) > max_torque_nm:
        raise ValueError(f"the wrench is beyond the bounds {max_force_n:g} N and {max_torque_nm:g} N m per component")
    return force, torque


POSE_NORM_TOLERANCE = 1e-3  # an incoming orientation's quaternion must have a norm this close to 1


def parse_pose(payload: bytes) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """(position [m], orientation [w, x, y, z], normalized) of a PoseStamped in the world frame; ValueError with
    the reason for one that does not decode, is in another frame, is not finite or whose quaternion is not a
    unit one."""
    msg = _in_world(payload, POSE_STAMPED, "the pose", "dic takes the end effector's equilibrium in the world frame")
    p, o = msg.pose.position, msg.pose.orientation
    position, quat = (p.x, p.y, p.z), (o.w, o.x, o.y, o.z)
    if not all(math.isfinite(v) for v in position + quat):
        raise ValueError(f"the pose is not finite: position {position}, orientation {quat}")
    norm = math.sqrt(sum(v * v for v in quat))
    if abs(norm - 1.0) > POSE_NORM_TOLERANCE:
        raise ValueError(f"the orientation's quaternion has norm {norm:.6g}, not 1")
    w, x, y, z = (v / norm for v in quat)
    return position, (w, x, y, z)
