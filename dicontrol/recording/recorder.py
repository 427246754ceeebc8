"""A running arm's traffic as Foxglove channels: into an MCAP file and, if asked, the live WebSocket view.

Channels (log time = the simulation time of the message, ns; the newest seen for those without one):

| topic | message | from | rate |
| --- | --- | --- | --- |
| /joint_states | foxglove.JointStates (position, velocity; effort: newest command) | plant/state, cmd | state rate |
| /ee_pose | foxglove.PoseInFrame (frame "world") | plant/ee | state rate |
| /tf | foxglove.FrameTransforms: every body from its parent, ee from its body (scene.py) | plant/state | state rate |
| /tf | and world -> equilibrium: the ee's pose at the equilibrium posture | gain rows | schedule rate |
| /scene | foxglove.SceneUpdate: bodies' geoms, surfaces (each second), the wrench's arrow | plant/state | state rate |
| /wrench | JSON {k, t, force, torque}: the external wrench that acted | plant/state | state rate |
| /contact | JSON {k, t, force, torque, penetration, contacts}; /scene: an arrow | plant/contact | state rate |
| /wrench_estimate | JSON {k, t, force, torque}: from the torque sensors | orchestrator/wrench_estimate | 10 Hz |
| /commands | JSON {k, t, u: per joint, step: per joint}: each joint's newest command | joint/*/cmd | state rate |
| /gains | JSON: each gain row as sent (joint, version, k_apply, rows, q_d, ...) | joint/*/gains | schedule rate |
| /stats | JSON {part, stats}: every part's counters, each second, and the final ones | stats/** | 1 Hz |
| /log | foxglove.Log: every part's log lines (INFO and above) | log/* | as they come |

Commands come at the control rate from every joint; only the newest per joint is decoded, at each
state message, so recording costs the parts little. Whatever does not decode is counted, never written.
"""

from __future__ import annotations

import json
import logging
import threading
import time
from typing import Any

import foxglove
from foxglove.channels import (
    FrameTransformsChannel,
    JointStatesChannel,
    LogChannel,
    PoseInFrameChannel,
    SceneUpdateChannel,
)
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    JointState,
    JointStates,
    Log,
    LogLevel,
    Pose,
    PoseInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from dicontrol.bus.interface import Bus, Message
from dicontrol.config.system_config import SystemConfig
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.wire import (
    EePose,
    PlantState,
    decode_command,
    decode_contact,
    decode_ee,
    decode_gains,
    decode_map,
    decode_state,
    decode_wrench_estimate,
)
from dicontrol.recording.scene import WORLD, ArmScene, Primitive, Transform, wrench_arrow
from dicontrol.runtime.rejections import Rejections

log = logging.getLogger("dic.record")

STATS_PERIOD_S = 1.0
MAX_TIME_S = 9.2e9  # simulation times must fit Foxglove's timestamps (ns in an unsigned 64-bit integer)
LEVELS = {
    "DEBUG": LogLevel.Debug,
    "INFO": LogLevel.Info,
    "WARNING": LogLevel.Warning,
    "ERROR": LogLevel.Error,
    "CRITICAL": LogLevel.Fatal,
}


def _stamp(t: float) -> Timestamp:
    sec = int(t // 1)
    return Timestamp(sec=sec, nsec=min(999_999_999, int(round((t - sec) * 1e9))))


SCENE_PERIOD_S = 1.0  # [s] of simulation time between two copies of the arm's geometry (for late viewers)


def arm_scene(cfg: SystemConfig) -> ArmScene:
    """The arm's frames and geometry, from the model the plant simulates."""
    from dicontrol.model.mujoco_model import load_mujoco_model
    from dicontrol.model.robots import get_robot

    spec = get_robot(cfg.robot)
    return ArmScene(load_mujoco_model(spec, cfg.surfaces, cfg.tip_radius_m), spec.ee_site)


def _pose(position: tuple[float, float, float], rotation: tuple[float, float, float, float]) -> Pose:
    w, x, y, z = rotation
    return Pose(
        position=Vector3(x=position[0], y=position[1], z=position[2]), orientation=Quaternion(x=x, y=y, z=z, w=w)
    )


def _frame(t: Transform, stamp: Timestamp) -> FrameTransform:
    w, x, y, z = t.rotation
    return FrameTransform(
        timestamp=stamp,
        parent_frame_id=t.parent,
        child_frame_id=t.child,
        translation=Vector3(x=t.translation[0], y=t.translation[1], z=t.translation[2]),
        rotation=Quaternion(x=x, y=y, z=z, w=w),
    )


def _entity(frame: str, shapes: list[Primitive], stamp: Timestamp) -> SceneEntity:
    def color(p: Primitive) -> Color:
        return Color(r=p.rgba[0], g=p.rgba[1], b=p.rgba[2], a=p.rgba[3])

    def size(p: Primitive) -> Vector3:
        return Vector3(x=p.size[0], y=p.size[1], z=p.size[2])

    return SceneEntity(
        timestamp=stamp,
        frame_id=frame,
        id=f"body:{frame}",
        frame_locked=True,
        cubes=[
            CubePrimitive(pose=_pose(p.position, p.rotation), size=size(p), color=color(p))
            for p in shapes
            if p.kind == "cube"
        ],
        spheres=[
            SpherePrimitive(pose=_pose(p.position, p.rotation), size=size(p), color=color(p))
            for p in shapes
            if p.kind == "sphere"
        ],
        cylinders=[
            CylinderPrimitive(
                pose=_pose(p.position, p.rotation), size=size(p), bottom_scale=1.0, top_scale=1.0, color=color(p)
            )
            for p in shapes
            if p.kind == "cylinder"
        ],
    )


class Recorder:
    """Subscribes on ``bus`` and logs to ``context``'s sinks (an MCAP writer, a WebSocket server)."""

    def __init__(self, bus: Bus, cfg: SystemConfig, context: foxglove.Context) -> None:
        self.bus, self.cfg = bus, cfg
        self.keys = Keys(cfg.arm)
        self.n = len(cfg.q0)
        self.scene = arm_scene(cfg)
        self.names = self.scene.joint_names
        self.geometry = self.scene.primitives()
        self.next_scene_t = 0.0  # simulation time at which the geometry is sent again [s]
        self.equilibrium_version = -1  # the newest gain version whose equilibrium was logged
        self.rejections = Rejections("recorder")
        self.t = 0.0  # the newest simulation time seen [s]
        self.counts: dict[str, int] = {}
        self.cmd_raw: list[bytes | None] = [None] * self.n
        self.u = [0.0] * self.n
        self.u_step = [-1] * self.n
        self.cmd_index = {self.keys.cmd(i): i for i in range(self.n)}
        self.u_bound = 1e6
        ctx = context
        self.ch_joints = JointStatesChannel("/joint_states", context=ctx)
        self.ch_pose = PoseInFrameChannel("/ee_pose", context=ctx)
        self.ch_tf = FrameTransformsChannel("/tf", context=ctx)
        self.ch_scene = SceneUpdateChannel("/scene", context=ctx)
        self.ch_log = LogChannel("/log", context=ctx)
        self.ch_json = {
            topic: foxglove.Channel(topic, message_encoding="json", context=ctx)
            for topic in ("/wrench", "/commands", "/gains", "/stats", "/contact", "/wrench_estimate")
        }
        self.surfaces = len(cfg.environment)
        self.pending_ee: dict[int, EePose] = {}
        self.decls = [
            bus.subscribe(self.keys.plant_state, self._on_state),
            bus.subscribe(self.keys.plant_ee, self._on_ee),
            bus.subscribe(self.keys.cmd("*"), self._on_cmd),
            bus.subscribe(f"{self.keys.prefix}/joint/*/gains", self._on_gains),
            bus.subscribe(self.keys.final_stats("*"), self._on_final_stats),
            bus.subscribe(f"{self.keys.prefix}/log/*", self._on_log),
            bus.subscribe(self.keys.wrench_estimate, self._on_estimate),
        ]
        if self.surfaces:
            self.decls.append(bus.subscribe(self.keys.plant_contact, self._on_contact))
        self.finals: set[str] = set()
        self.failures = 0  # messages that raised while being recorded (logged), beside those rejected

    def _count(self, topic: str) -> None:
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def _time(self, key: str, t: float) -> bool:
        """Whether a message's simulation time can be a log time; if not it is rejected (counted)."""
        if 0.0 <= t < MAX_TIME_S:
            return True
        self.rejections.reject(key, f"simulation time {t!r} s is not in [0, {MAX_TIME_S:g}) s")
        return False

    def _ns(self, t: float | None = None) -> int:
        return int(round((self.t if t is None else t) * 1e9))

    # --- handlers (the recorder's driver thread) ------------------------------------------

    def _on_state(self, msg: Message) -> bool:
        try:
            st: PlantState = decode_state(msg.payload, self.n)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        if not self._time(msg.key, st.t):
            return False
        self.t = max(self.t, st.t)
        for i, raw in enumerate(self.cmd_raw):
            if raw is not None:
                try:
                    cmd = decode_command(raw, self.u_bound)
                    self.u[i], self.u_step[i] = cmd.u, cmd.k
                except Exception as exc:
                    self.rejections.reject_error(self.keys.cmd(i), exc)
                self.cmd_raw[i] = None
        ns, stamp = self._ns(st.t), _stamp(st.t)
        self.ch_joints.log(
            JointStates(
                timestamp=stamp,
                joints=[
                    JointState(name=self.names[i], position=st.q[i], velocity=st.dq[i], effort=self.u[i])
                    for i in range(self.n)
                ],
            ),
            log_time=ns,
        )
        self.ch_json["/wrench"].log(
            {"k": st.k, "t": st.t, "force": list(st.wrench[:3]), "torque": list(st.wrench[3:])}, log_time=ns
        )
        self.ch_json["/commands"].log({"k": st.k, "t": st.t, "u": list(self.u), "step": list(self.u_step)}, log_time=ns)
        self.ch_tf.log(FrameTransforms(transforms=[_frame(t, stamp) for t in self.scene.transforms(st.q)]), log_time=ns)
        self._log_scene(st.t, stamp, ns, st.wrench[:3])
        for topic in ("/joint_states", "/wrench", "/commands", "/tf", "/scene"):
            self._count(topic)
        return True

    def _log_scene(self, t: float, stamp: Timestamp, ns: int, force: tuple[float, ...]) -> None:
        """The wrench's arrow at the end effector (none when no force acts) and, each second, the geometry."""
        entities = []
        if t >= self.next_scene_t:
            entities = [_entity(frame, shapes, stamp) for frame, shapes in self.geometry.items()]
            self.next_scene_t = t + SCENE_PERIOD_S
        arrows = self._tip_arrow(force, Color(r=1.0, g=0.3, b=0.1, a=1.0))  # at st.q (transforms)
        entities.append(SceneEntity(timestamp=stamp, frame_id=WORLD, id="wrench", frame_locked=False, arrows=arrows))
        self.ch_scene.log(SceneUpdate(entities=entities), log_time=ns)

    def _on_contact(self, msg: Message) -> bool:
        try:
            c = decode_contact(msg.payload, self.surfaces)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        if not self._time(msg.key, c.t):
            return False
        ns, stamp = self._ns(c.t), _stamp(c.t)
        self.ch_json["/contact"].log(
            {
                "k": c.k,
                "t": c.t,
                "force": list(c.force),
                "torque": list(c.torque),
                "penetration": list(c.penetration),
                "contacts": c.contacts,
            },
            log_time=ns,
        )
        # the surface's push, at the tip (the site where the newest state put it)
        arrows = self._tip_arrow(c.force, Color(r=0.1, g=0.5, b=1.0, a=1.0))
        self.ch_scene.log(
            SceneUpdate(
                entities=[SceneEntity(timestamp=stamp, frame_id=WORLD, id="contact", frame_locked=False, arrows=arrows)]
            ),
            log_time=ns,
        )
        self._count("/contact")
        return True

    def _on_estimate(self, msg: Message) -> bool:
        try:
            e = decode_wrench_estimate(msg.payload)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        if not self._time(msg.key, e.t):
            return False
        self.ch_json["/wrench_estimate"].log(
            {"k": e.k, "t": e.t, "force": list(e.force), "torque": list(e.torque)}, log_time=self._ns(e.t)
        )
        self._count("/wrench_estimate")
        return True

    def _tip_arrow(self, force: tuple[float, ...], color: Color) -> list[ArrowPrimitive]:
        """A force [N] as an arrow at the end effector, where the newest state put it (none for no force)."""
        arrow = wrench_arrow(force)
        if arrow is None:
            return []
        rotation, length = arrow
        p = self.scene.data.site_xpos[self.scene.site]
        return [
            ArrowPrimitive(
                pose=_pose((float(p[0]), float(p[1]), float(p[2])), rotation),
                shaft_length=0.8 * length,
                shaft_diameter=0.01,
                head_length=0.2 * length,
                head_diameter=0.025,
                color=color,
            )
        ]

    def _on_ee(self, msg: Message) -> bool:
        try:
            ee = decode_ee(msg.payload)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        if not self._time(msg.key, ee.t):
            return False
        ns, stamp = self._ns(ee.t), _stamp(ee.t)
        w, x, y, z = ee.quat
        position = Vector3(x=ee.pos[0], y=ee.pos[1], z=ee.pos[2])
        rotation = Quaternion(x=x, y=y, z=z, w=w)
        self.ch_pose.log(
            PoseInFrame(timestamp=stamp, frame_id="world", pose=Pose(position=position, orientation=rotation)),
            log_time=ns,
        )
        self._count("/ee_pose")
        return True

    def _on_cmd(self, msg: Message) -> bool:
        i = self.cmd_index.get(msg.key)
        if i is None:
            self.rejections.reject(msg.key, "not a command key of this arm")
            return False
        self.cmd_raw[i] = msg.payload  # decoded at the next state message, if still the newest
        return True

    def _on_gains(self, msg: Message) -> bool:
        try:
            joint = int(msg.key.split("/")[-2])
            row = decode_gains(msg.payload, self.n, joint)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        if not self._time(msg.key, row.t_apply):
            return False
        self.ch_json["/gains"].log(
            {
                "joint": row.joint,
                "version": row.version,
                "k_apply": row.k_apply,
                "t_apply": row.t_apply,
                "stiffness_row": list(row.stiffness_row),
                "damping_row": list(row.damping_row),
                "q_d": list(row.q_d),
                "decoupler": row.decoupler,
                "dq_d": list(row.dq_d),
                "inertia_row": list(row.inertia_row),
                "set_count": row.set_count,
            },
            log_time=self._ns(row.t_apply),
        )
        self._count("/gains")
        if row.version > self.equilibrium_version:  # every joint's row carries the same q_d: once per version
            self.equilibrium_version = row.version
            t_eq = self.scene.equilibrium(row.q_d)
            self.ch_tf.log(
                FrameTransforms(transforms=[_frame(t_eq, _stamp(row.t_apply))]), log_time=self._ns(row.t_apply)
            )
        return True

    def _on_final_stats(self, msg: Message) -> bool:
        part = msg.key.split("/")[-2]
        try:
            stats = decode_map(msg.payload, "final statistics")
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        self._log_stats(part, stats, final=True)
        self.finals.add(part)
        return True

    def _log_stats(self, part: str, stats: dict[str, Any], final: bool) -> None:
        try:  # JSON: statistics holding what JSON cannot (bytes) are refused, not written half
            self.ch_json["/stats"].log(
                json.dumps({"part": part, "final": final, "stats": stats}).encode(), log_time=self._ns()
            )
        except (TypeError, ValueError) as exc:
            self.rejections.reject(self.keys.stats(part), f"statistics that are not JSON: {exc}")
            return
        self._count("/stats")

    def _on_log(self, msg: Message) -> bool:
        part = msg.key.split("/")[-1]
        try:
            line = decode_map(msg.payload, "log line")
            level, text = line.get("level"), line.get("message")
            if level not in LEVELS or not isinstance(text, str):
                raise ValueError(f"a log line needs a level of {sorted(LEVELS)} and a message, got {level!r}")
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        dropped = line.get("dropped")
        if isinstance(dropped, int) and dropped > 0:
            text = f"({dropped} lines dropped before this one) {text}"
        self.ch_log.log(
            Log(timestamp=_stamp(self.t), level=LEVELS[level], message=text, name=part), log_time=self._ns()
        )
        self._count("/log")
        return True

    # --- driving -------------------------------------------------------------------------------

    def poll_stats(self) -> None:
        """Every part's live counters, once (the driver calls this every STATS_PERIOD_S)."""
        for reply in self.bus.query(self.keys.stats_all, timeout_s=0.5):
            part = reply.key.split("/")[-1]
            try:
                self._log_stats(part, decode_map(reply.payload, "stats"), final=False)
            except Exception as exc:
                self.rejections.reject_error(reply.key, exc)

    def close(self) -> None:
        for d in self.decls:
            d.undeclare()


class RecorderThread:
    """A Recorder's driver: delivers its messages and asks for the statistics each second, on one thread."""

    def __init__(self, recorder: Recorder) -> None:
        self.recorder = recorder
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True, name="dic-recorder")
        self._thread.start()

    def _run(self) -> None:
        bus = self.recorder.bus
        next_stats = time.monotonic() + STATS_PERIOD_S
        while not self._stop.is_set():
            try:
                bus.wait(0.1)
                if time.monotonic() >= next_stats:
                    self.recorder.poll_stats()
                    next_stats = time.monotonic() + STATS_PERIOD_S
            except Exception:  # a recorder must go on recording whatever one message did
                log.exception("recorder: a message could not be recorded; going on")
                self.recorder.failures += 1

    def stop(self, finals: set[str] | None = None, timeout_s: float = 3.0) -> None:
        """Stop, after waiting up to ``timeout_s`` for the final statistics of ``finals``."""
        deadline = time.monotonic() + timeout_s
        while finals and not finals <= self.recorder.finals and time.monotonic() < deadline:
            time.sleep(0.05)
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.recorder.bus.poll()


class Recording:
    """A recorder of the arm on ``bus`` writing to an MCAP file and/or serving the live view.

    ``live_port``: serve Foxglove's WebSocket view on 127.0.0.1 at that port (0: none).
    """

    def __init__(self, bus: Bus, cfg: SystemConfig, mcap_path: Any = None, live_port: int = 0) -> None:
        if mcap_path is None and not live_port:
            raise ValueError("a recording needs an MCAP file, a live port, or both")
        self.context = foxglove.Context()
        self.writer = (
            None
            if mcap_path is None
            else foxglove.open_mcap(str(mcap_path), allow_overwrite=True, context=self.context)
        )
        self.server = None
        try:
            if live_port:
                # loopback only, whatever the SDK's default: the view has no authentication (docs/security.md)
                self.server = foxglove.start_server(
                    name=f"dic {cfg.arm}", host="127.0.0.1", port=live_port, context=self.context
                )
            self.recorder = Recorder(bus, cfg, self.context)
        except BaseException:  # a port in use, a model that cannot be read: close what was opened
            if self.writer is not None:
                self.writer.close()
            if self.server is not None:
                self.server.stop()
            raise
        self.thread = RecorderThread(self.recorder)
        self.path = mcap_path

    def stop(self, finals: set[str] | None = None) -> dict[str, Any]:
        """Stop and close the file; return what was recorded (messages per topic, rejected)."""
        self.thread.stop(finals)
        self.recorder.close()
        if self.writer is not None:
            self.writer.close()
        if self.server is not None:
            self.server.stop()
        return {
            "messages": dict(self.recorder.counts),
            "rejected": self.recorder.rejections.snapshot()["rejected"],
            "failures": self.recorder.failures,
        }
