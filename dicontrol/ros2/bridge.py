"""`dic ros2-bridge`: a part of its own that attaches to a running arm, as `dic record` does, and speaks
rmw_zenoh (dicontrol/ros2/rmw_zenoh.py) so that ROS 2 tools see it, never in the control path.

Out, at the plant's state rate: ``sensor_msgs/JointState`` on ``joint_states`` (the model's joint names,
angles, velocities), ``tf2_msgs/TFMessage`` on ``/tf`` (every body from its parent and ``ee``, as in
recordings), ``geometry_msgs/PoseStamped`` of the end effector on ``ee_pose`` (frame ``world``); at the
estimate rate ``geometry_msgs/WrenchStamped`` on ``external_wrench``, the wrench the joints' torque
sensors estimate (world frame, at the end effector; franka_ros's F_ext). In: ``geometry_msgs/WrenchStamped``
on ``wrench``, applied at the end effector in the world frame; ``geometry_msgs/PoseStamped`` on
``equilibrium_pose`` (franka_ros's name), the end effector's equilibrium in the world frame, solved to a
posture by the orchestrator (a `dic set` pose request; the newest of each EQUILIBRIUM_PERIOD_S). Names without
a leading '/' are in ``--namespace``. Every incoming sample is checked (its attachment, its CDR, its frame,
finiteness, the plant's bounds, a unit quaternion; the orchestrator's own refusals of a pose): a bad one is
refused with the reason and counted, never applied.
"""

from __future__ import annotations

import collections
import functools
import logging
import queue
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import zenoh

from coupler.task_space import quat_to_matrix, rotation_vector
from dicontrol.bus.interface import Message
from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus
from dicontrol.common.errors import WireError
from dicontrol.config.command_defaults import ROS_DOMAIN
from dicontrol.config.system_config import SystemConfig
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.ros2_topics import IN, OUT, bridge_node_name
from dicontrol.protocol.wire import (
    Wrench,
    decode_ee,
    decode_map,
    decode_state,
    decode_wrench_estimate,
    encode_map,
    encode_wrench,
)
from dicontrol.recording.recorder import arm_scene
from dicontrol.ros2 import messages as ros
from dicontrol.ros2.rmw_zenoh import (
    PUBLISHER,
    SUBSCRIPTION,
    Node,
    attachment,
    fully_qualified,
    gid_of,
    parse_attachment,
    qos_string,
    topic_key,
)
from dicontrol.runtime.rejections import Rejections

log = logging.getLogger("dic.ros2")

EQUILIBRIUM_PERIOD_S = 0.1  # [s]: the bridge sends the orchestrator at most one pose this often (the newest)
INBOX_MAX = 256  # ROS samples waiting for the bridge's loop at most (it may wait 2 s on a pose request); more: refused
MAX_SAMPLE_AGE_S = 2.0  # [s]: a ROS sample whose source time is further from this host's clock is refused
PUBLISHERS_KEPT = 1024  # publishers (GIDs) whose last sequence number is kept, the oldest forgotten first


@dataclass
class _Out:
    """One ROS publisher: its Zenoh publisher, GID and the next sequence number."""

    publisher: Any
    gid: bytes
    sequence: int = 1


class Ros2Bridge:
    """The arm ``cfg.arm`` on ``bus`` as ROS 2 node ``node_name`` in ``namespace`` on ROS domain ``domain``."""

    def __init__(
        self,
        bus: ZenohBus,
        cfg: SystemConfig,
        domain: int = ROS_DOMAIN,
        namespace: str = "/",
        node_name: str | None = None,
    ) -> None:
        self.bus, self.cfg, self.keys = bus, cfg, Keys(cfg.arm)
        self.scene = arm_scene(cfg)
        self.names = self.scene.joint_names
        self.rejections = Rejections("ros2-bridge")
        session: zenoh.Session = bus.session
        node = Node(domain, str(session.info.zid()), 0, namespace, node_name or bridge_node_name(cfg.arm))
        self.tokens = [session.liveliness().declare_token(node.token())]
        self.out: dict[str, _Out] = {}
        self.in_keys: dict[str, str] = {}  # short name -> Zenoh key of each ROS input
        self.ros_subs: list[Any] = []
        self.inbox: queue.Queue[tuple[str, bytes, bytes | None]] = queue.Queue(maxsize=INBOX_MAX)
        # (input, GID) -> its last sequence number: a sample must come after it (no replay, no reordering)
        self.last_sequence: collections.OrderedDict[tuple[str, bytes], int] = collections.OrderedDict()
        self.topics: dict[str, str] = {}  # short name -> full name
        entity = 1
        for short, ros_type in {**OUT, **IN}.items():
            full = fully_qualified(namespace, short)
            self.topics[short] = full
            token = node.entity_token(
                entity,
                PUBLISHER if short in OUT else SUBSCRIPTION,
                full,
                ros_type,
                ros.type_hash(ros_type),
                qos_string(depth=10),
            )
            key = topic_key(domain, full, ros_type, ros.type_hash(ros_type))
            if short in OUT:
                self.out[short] = _Out(session.declare_publisher(key), gid_of(token))
            else:
                self.in_keys[short] = key
                self.ros_subs.append(session.declare_subscriber(key, functools.partial(self._on_ros, short)))
            self.tokens.append(session.liveliness().declare_token(token))
            entity += 1
        self.wrench_pub = bus.publisher(self.keys.plant_wrench)
        self.decls = [
            bus.subscribe(self.keys.plant_state, self._on_state),
            bus.subscribe(self.keys.plant_ee, self._on_ee),
            bus.subscribe(self.keys.wrench_estimate, self._on_estimate),
        ]
        self.sent = {short: 0 for short in OUT}
        self.applied = 0
        self.poses_sent = 0
        self.pending_pose: tuple[float, ...] | None = None  # the newest pose not yet sent to the orchestrator
        self.next_pose_s = 0.0  # monotonic time from which the next may go
        log.info(
            "ros2-bridge: arm %s as node %s on ROS domain %d: %s",
            cfg.arm,
            node.name,
            domain,
            ", ".join(f"{self.topics[s]} ({t})" for s, t in {**OUT, **IN}.items()),
        )

    def _put(self, short: str, payload: bytes) -> None:
        out = self.out[short]
        out.publisher.put(payload, attachment=attachment(out.sequence, time.time_ns(), out.gid))
        out.sequence += 1
        self.sent[short] += 1

    def _on_state(self, msg: Message) -> bool:
        try:
            st = decode_state(msg.payload, self.scene.model.nq)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        self._put("joint_states", ros.joint_state(st.t, self.names, st.q, st.dq, []))
        self._put("/tf", ros.tf_message(st.t, self.scene.transforms(st.q)))
        return True

    def _on_ee(self, msg: Message) -> bool:
        try:
            ee = decode_ee(msg.payload)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        self._put("ee_pose", ros.pose_stamped(ee.t, "world", ee.pos, ee.quat))
        return True

    def _on_estimate(self, msg: Message) -> bool:
        try:
            e = decode_wrench_estimate(msg.payload)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        self._put("external_wrench", ros.wrench_stamped(e.t, "world", e.force, e.torque))
        return True

    def _on_ros(self, short: str, sample: zenoh.Sample) -> None:  # Zenoh's thread: hand it to the bridge's loop
        extra = sample.attachment
        try:
            self.inbox.put_nowait((short, sample.payload.to_bytes(), None if extra is None else extra.to_bytes()))
        except queue.Full:  # the loop is behind (a pose request waits for the orchestrator): refused, counted
            self.rejections.reject(self.in_keys[short], f"the bridge's inbox is full ({INBOX_MAX} waiting)")

    def _apply_inputs(self) -> None:
        while True:
            try:
                short, payload, extra = self.inbox.get_nowait()
            except queue.Empty:
                break
            try:
                self._check_order_and_age(short, *parse_attachment(extra))
                if short == "wrench":
                    force, torque = ros.parse_wrench(payload, self.cfg.max_force_n, self.cfg.max_torque_nm)
                else:
                    position, quat = ros.parse_pose(payload)
            except ValueError as exc:
                self.rejections.reject(self.in_keys[short], str(exc))
                continue
            if short == "wrench":
                self.wrench_pub.put(
                    encode_wrench(Wrench((force[0], force[1], force[2]), (torque[0], torque[1], torque[2])))
                )
                self.applied += 1
            else:
                self.pending_pose = (*position, *rotation_vector(quat_to_matrix(np.array(quat))).tolist())
        if self.pending_pose is not None and time.monotonic() >= self.next_pose_s:
            self._send_pose(self.pending_pose)

    def _check_order_and_age(self, short: str, sequence: int, stamp_ns: int, gid: bytes) -> None:
        """ValueError unless the sample comes after its publisher's last one (by GID) and its source time is within
        MAX_SAMPLE_AGE_S of this host's clock; the sequence number is recorded either way."""
        key = (short, gid)
        last = self.last_sequence.pop(key, None)
        self.last_sequence[key] = sequence if last is None else max(last, sequence)
        while len(self.last_sequence) > PUBLISHERS_KEPT:
            self.last_sequence.popitem(last=False)
        if last is not None and sequence <= last:
            raise ValueError(f"sequence number {sequence} is not after this publisher's {last}: replayed or reordered")
        behind = time.time() - stamp_ns * 1e-9
        if abs(behind) > MAX_SAMPLE_AGE_S:
            raise ValueError(
                f"its source time is {abs(behind):.1f} s {'behind' if behind > 0 else 'ahead of'} this host's clock, "
                f"more than {MAX_SAMPLE_AGE_S:g} s: stale, or the hosts' clocks disagree"
            )

    def _send_pose(self, pose: tuple[float, ...]) -> None:
        """A `dic set` pose request to the orchestrator; its refusal is counted on the ROS input, with its reason."""
        self.pending_pose = None
        self.next_pose_s = time.monotonic() + EQUILIBRIUM_PERIOD_S
        replies = self.bus.query(self.keys.set_request, payload=encode_map({"pose": list(pose)}), timeout_s=2.0)
        if not replies:
            self.rejections.reject(self.in_keys["equilibrium_pose"], "the orchestrator did not answer within 2 s")
            return
        try:
            reply = decode_map(replies[0].payload, "set reply")
        except WireError as exc:
            self.rejections.reject_error(self.keys.set_request, exc)
            return
        if not reply.get("ok"):
            self.rejections.reject(
                self.in_keys["equilibrium_pose"], f"the orchestrator refused it: {reply.get('error')}"
            )
            return
        self.poses_sent += 1

    def step(self, timeout_s: float = 0.1) -> None:
        """Deliver what came from the arm and apply what came from ROS, waiting up to ``timeout_s``."""
        self.bus.wait(timeout_s)
        self._apply_inputs()

    def close(self) -> dict[str, Any]:
        """Undeclare everything; return what was sent, applied and refused."""
        for d in self.decls:
            d.undeclare()
        for sub in self.ros_subs:
            sub.undeclare()
        for out in self.out.values():
            out.publisher.undeclare()
        for token in self.tokens:
            token.undeclare()
        return {
            "sent": dict(self.sent),
            "wrenches_applied": self.applied,
            "poses_sent": self.poses_sent,
            "refused": dict(self.rejections.counts),
            "last_reasons": dict(self.rejections.last_reason),
        }


def run_bridge(opts: BusOptions, arm: str, domain: int, namespace: str, duration_s: float | None) -> dict[str, Any]:
    """`dic ros2-bridge`: attach to arm ``arm`` and bridge it until ``duration_s`` wall seconds or a stop signal."""
    from dicontrol.launch.client import running_config
    from dicontrol.runtime.lifecycle import Shutdown, install_signal_handlers

    install_signal_handlers()
    cfg = running_config(opts, arm, "ros2-bridge")
    bus = ZenohBus.open(opts, "ros2-bridge")
    bridge = Ros2Bridge(bus, cfg, domain, namespace)
    deadline = None if duration_s is None else time.monotonic() + duration_s
    try:
        while deadline is None or time.monotonic() < deadline:
            bridge.step()
    except Shutdown:
        pass
    finally:
        summary = bridge.close()
        bus.close()
    log.info(
        "ros2-bridge: sent %s, applied %d wrenches, refused %s%s",
        summary["sent"],
        summary["wrenches_applied"],
        summary["refused"] or "nothing",
        f" (the last because: {'; '.join(summary['last_reasons'].values())})" if summary["refused"] else "",
    )
    return summary
