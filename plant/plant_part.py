"""The plant on a bus: ArmSimulation, its sensing out and commands in, and its counters.

Per step k it publishes each joint's sensing on that joint's key (and, every
state period, the ground truth on plant/state and plant/ee); it integrates one
control period with, for each joint, the newest command delivered. A joint
whose newest command is older than step k is *late* for that step: the
actuator holds its last command (as libfranka reuses the last one), and the
step is counted per joint. Its drivers (plant/drivers.py) decide when a step
is integrated: in lockstep once every joint's command for k has gone through
its link, in real time on the wall clock.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from dicontrol.bus.impaired_bus import delay_allowance_steps
from dicontrol.bus.interface import Bus, Message
from dicontrol.config.system_config import SystemConfig
from dicontrol.model.mujoco_model import model_facts
from dicontrol.model.robot_spec import velocity_limits
from dicontrol.model.robots import get_robot
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.part_stats import (
    AgentTokenEvent,
    BrakeEvent,
    LostBrake,
    PlantEvent,
    PlantStats,
    ReleaseEvent,
    SafeStop,
    encode_stats,
    links_of,
    loop_timing,
    plain_extra,
    stats_to_map,
)
from dicontrol.protocol.wire import (
    ContactState,
    DriveCommand,
    Sense,
    StepLimit,
    decode_command,
    decode_drive,
    decode_step_limit,
    decode_wrench,
    encode_contact,
    encode_ee,
    encode_sense,
    encode_state,
)
from dicontrol.runtime.rejections import Rejections
from joint_agent.drive import Drive, DriveParams
from plant.safe_stop import BRAKE_DAMPING, Violation, velocity_violation
from plant.simulation import ArmSimulation

log = logging.getLogger("dic.plant")

SUCCESS_WINDOW = 100  # command periods over which the command success rate is reported (libfranka's window)
EVENTS_KEPT = 100
MAX_SCHEDULED_PUSHES = 64  # pushes waiting for the step they name, kept at most (more are refused)
STEP_LIMIT_LEASE_S = 10.0  # a step limit not renewed for this long [s, wall clock] lapses: the plant runs on
MAX_PENDING_DRIVE = 4  # drive commands per joint waiting for their step (an agent has one or two ahead)


class PlantPart:
    def __init__(self, bus: Bus, cfg: SystemConfig, record: Path | None = None) -> None:
        self.bus, self.cfg = bus, cfg
        self.keys = Keys(cfg.arm)
        self.sim = ArmSimulation(cfg)
        self.n = self.sim.n
        self.u_bound = 10.0 * self.sim.torque_limits  # commands beyond are nonsense, not saturation
        self.rejections = Rejections("plant")
        # --pd-loop drive: each joint's drive runs here every step on the drive command in force; an agent
        # sends one per decoupler period (P steps), stamped with the step it applies from.
        self.drive_mode = cfg.pd_loop == "drive"
        self.command_period = cfg.command_period_steps
        self.lead = cfg.drive_lead  # drive mode: commands apply this many steps after the sensing
        self.first_step = 0  # the step this plant started or resumed at (its drivers set it)
        self.cmd_keys = [(self.keys.drive if self.drive_mode else self.keys.cmd)(i) for i in range(self.n)]
        self.cmd_index = {key: i for i, key in enumerate(self.cmd_keys)}
        self.u = np.zeros(self.n)  # newest command delivered per joint [N m] (agent mode)
        self.u_step = [-1] * self.n  # its step stamp; drive mode: the stamp of the drive command in force
        spec = get_robot(cfg.robot)
        self.drives = [
            Drive(DriveParams.from_config(cfg, u_max, lim))
            for u_max, lim in zip(model_facts(spec).torque_limits, model_facts(spec).joint_limits, strict=True)
        ]
        self.drive_cmd: list[DriveCommand | None] = [None] * self.n  # the drive command in force per joint
        self.drive_pending: list[dict[int, DriveCommand]] = [{} for _ in range(self.n)]  # stamp -> command
        self.late_commands = [0] * self.n
        self.command_periods = [0] * self.n  # command periods integrated per joint (late ones included)
        self.late_streak = [0] * self.n  # consecutive steps integrated with a held command, per joint
        self.longest_late_streak = [0] * self.n
        self.recent_on_time: list[deque[bool]] = [deque(maxlen=SUCCESS_WINDOW) for _ in range(self.n)]
        self.count_lock = threading.Lock()  # integrate() counts while a stats query may read
        self.pending_wrench: tuple[np.ndarray, np.ndarray] | None = None  # the newest push without a step
        self.scheduled_pushes: list[tuple[int, np.ndarray, np.ndarray]] = []  # (step, force, torque), in arrival order
        self.late_pushes = 0  # pushes that came after the step they named (applied at the next step)
        # Lockstep: an experiment's client may hold the plant at a step (plant/step_limit), renewed as it waits.
        self.step_limit: StepLimit | None = None
        self.step_limit_heard = 0.0  # when the limit in force came [s, time.monotonic()]
        self.step_limit_lapses = 0
        scale = cfg.velocity_limit_scale
        self.velocity_limits = None if scale is None else np.array(velocity_limits(get_robot(cfg.robot))) * scale
        self.safe_stop: Violation | None = None  # latched once a joint exceeds its velocity limit
        self.hold_u = np.zeros(self.n)  # actuator torque while stopped [N m]
        # A command as old as the impairments may delay it is not lost: the timeout counts beyond that.
        allowance = delay_allowance_steps(cfg.impairment_rules, "cmd", cfg.dt, self.n)
        self.cmd_timeout = None if cfg.cmd_timeout_steps is None else cfg.cmd_timeout_steps + allowance
        # A command's age counts from the end of its period: a drive command is P - 1 steps old on schedule.
        # The brakes come off once no command has been older than this for release_steps (hysteresis).
        base = cfg.cmd_timeout_steps if cfg.cmd_timeout_steps is not None else cfg.brake_release_steps
        self.steady_age = max(1, base // 2) + allowance
        self.release_steps = cfg.brake_release_steps
        self.steady_steps = 0  # consecutive steps with every joint's command at most steady_age old
        self.lost_brake: LostBrake | None = None  # why and since when the brakes hold a lost command
        self.braked_steps = 0
        # What the plant saw of the agents coming and going, and its brakes, with the monotonic time [s].
        self.events: deque[PlantEvent] = deque(maxlen=EVENTS_KEPT)
        self.agent_keys = {self.keys.alive(f"agent{i}"): i for i in range(self.n)}
        self.decls: list[Any] = [
            bus.subscribe(
                (self.keys.drive if self.drive_mode else self.keys.cmd)("*"),
                self._on_drive if self.drive_mode else self._on_cmd,
                hot=True,
            ),
            bus.subscribe(self.keys.plant_wrench, self._on_wrench),
        ]
        if cfg.mode == "lockstep":
            self.decls.append(bus.subscribe(self.keys.plant_step_limit, self._on_step_limit))
        self.pub_sense = [bus.publisher(self.keys.sense(i)) for i in range(self.n)]
        self.pub_state = bus.publisher(self.keys.plant_state)
        self.pub_ee = bus.publisher(self.keys.plant_ee)
        self.pub_contact = bus.publisher(self.keys.plant_contact) if cfg.environment else None
        self.decls.append(
            bus.serve(self.keys.stats("plant"), lambda key, _: [(key, encode_stats(self.stats()))], reads_payload=False)
        )
        self.decls.append(bus.declare_token(self.keys.alive("plant")))
        self.decls.append(bus.watch_alive(self.keys.alive("*"), self._on_alive))
        self.record = record
        self.trace: list[np.ndarray] = []
        self.wrench_applied = np.zeros(6)  # wrench that acted over the step just integrated
        self.current_sense: list[bytes] = []
        self.extra_stats: dict[str, Any] = {}  # filled by the driver (loop timing, resends)

    @property
    def k(self) -> int:
        return self.sim.k

    @property
    def braked(self) -> bool:
        """Whether the brakes hold the arm (a safe stop, or a lost command): commands are not applied."""
        return self.safe_stop is not None or self.lost_brake is not None

    def resume(self, k: int, q: np.ndarray) -> None:
        """Start from step k at posture q [rad] with the brakes on: a plant started again after one died.

        The brakes are released as after a lost command, once every joint's commands come on time.
        """
        self.sim.resume(k, q)
        self._engage_lost_brake(k, list(range(self.n)), "resumed")

    def hold_until_commanded(self) -> None:
        """Start with the brakes on, released as after a lost command once every joint's commands flow.

        For real time, where the plant never waits: agents that start late (a loaded machine) would
        otherwise leave their joints without torque for the first steps.
        """
        if not self.braked:
            self._engage_lost_brake(self.sim.k, list(range(self.n)), "start")

    def snapshot(self) -> dict[str, Any]:
        """The statistics' wire map (``stats()`` as `stats/plant` answers it)."""
        return stats_to_map(self.stats())

    def stats(self) -> PlantStats:
        """The plant's statistics now (a query runs this on a transport thread while the driver steps)."""
        rejections = self.rejections.snapshot()
        with self.count_lock:
            recent = [list(r) for r in self.recent_on_time]
            late = tuple(self.late_commands)
            periods = tuple(self.command_periods)
            longest = tuple(self.longest_late_streak)
            events = tuple(self.events)
        extra = plain_extra(self.extra_stats)
        resumed_at = extra.pop("resumed_at", None)
        loop = loop_timing(extra)
        lost = self.lost_brake
        stop = self.safe_stop
        return PlantStats(
            part=rejections["part"],
            rejected=rejections["rejected"],
            last_reason=rejections["last_reason"],
            k=self.sim.k,
            steps=self.sim.k,
            late_commands=late,
            longest_late_streak=longest,
            command_periods=periods,
            pd_loop=self.cfg.pd_loop,
            safe_stop=None if stop is None else SafeStop(stop.k, stop.joint, stop.velocity, stop.limit),
            lost_brake=lost,
            braked_steps=self.braked_steps,
            events=events,
            cmd_timeout_steps=self.cmd_timeout,
            command_success_rate=tuple(sum(r) / len(r) if r else None for r in recent),
            wrench=tuple(float(v) for v in self.sim.wrench),
            links=links_of(self.bus.counters()),
            late_pushes=self.late_pushes,
            step_limit=None if self.step_limit is None else self.step_limit.through,
            step_limit_lapses=self.step_limit_lapses,
            resumed_at=resumed_at,
            loop=loop,
            extra=extra,
        )

    def close(self) -> None:
        for d in self.decls:
            d.undeclare()
        for pub in [*self.pub_sense, self.pub_state, self.pub_ee, *([self.pub_contact] if self.pub_contact else [])]:
            pub.undeclare()

    # --- handlers (driver thread) -----------------------------------------------------------

    def _decoded(self, msg: Message, decode: Callable[[bytes, float], Any]) -> tuple[int, Any] | None:
        """(joint, decoded command) of a message on a command key, or None once refused and counted."""
        i = self.cmd_index.get(msg.key)
        if i is None:  # counted under the wildcard: foreign keys cannot grow the counters without bound
            wildcard = (self.keys.drive if self.drive_mode else self.keys.cmd)("*")
            self.rejections.reject(wildcard, f"{msg.key} is not a command key of this arm")
            return None
        if self.rejections.bad_stamp(msg):
            return None
        try:
            return i, decode(msg.payload, float(self.u_bound[i]))
        except Exception as exc:  # WireError, or a decoder bug: either way never applied
            self.rejections.reject_error(msg.key, exc)
            return None

    def _on_cmd(self, msg: Message) -> bool:
        got = self._decoded(msg, decode_command)
        if got is None:
            return False
        i, cmd = got
        step = cmd.k if msg.stamp is None else msg.stamp
        if step > self.sim.k:
            self.rejections.reject(msg.key, f"command for step {step}, ahead of the plant's step {self.sim.k}")
            return False
        if step > self.u_step[i]:  # older ones (resends, reordered) are superseded
            self.u[i] = cmd.u
            self.u_step[i] = step
        return True

    def _on_drive(self, msg: Message) -> bool:
        """A drive command: filed under the step it applies from (its stamp), at most a period ahead."""
        got = self._decoded(msg, decode_drive)
        if got is None:
            return False
        i, cmd = got
        step = cmd.k if msg.stamp is None else msg.stamp
        if step > self.sim.k + self.command_period:
            self.rejections.reject(
                msg.key,
                f"drive command for step {step}, more than a command period "
                f"({self.command_period} steps) ahead of the plant's step {self.sim.k}",
            )
            return False
        if not step <= cmd.k <= step + self.lead:
            # its set-point moves from cmd.k: an agent stamps a command with the step it applies at, or
            # (at a start) the lead earlier
            self.rejections.reject(
                msg.key,
                f"drive command computed for step {cmd.k} stamped {step}: a command "
                f"applies from its own step or at most {self.lead} steps before it",
            )
            return False
        pending = self.drive_pending[i]
        if step <= self.u_step[i] or step in pending:
            return True  # a resend, or superseded: the one filed first stays
        due = [s for s in pending if s <= self.sim.k]
        if step <= self.sim.k and due and step < max(due):
            return True  # older than one already due (a burst after the plant itself was late): superseded
        if len(pending) >= MAX_PENDING_DRIVE:
            self.rejections.reject(msg.key, f"drive command for step {step}: {MAX_PENDING_DRIVE} are waiting already")
            return False
        pending[step] = cmd
        for s in due:
            if s < step <= self.sim.k:
                del pending[s]  # of the commands due now only the newest will apply
        return True

    def _promote_drive_commands(self, k: int) -> None:
        """Drive mode: each joint's newest drive command stamped at most k comes into force."""
        for i, pending in enumerate(self.drive_pending):
            due = [s for s in pending if s <= k]
            if due:
                s = max(due)
                self.drive_cmd[i], self.u_step[i] = pending[s], s
                for old in due:
                    del pending[old]

    def senses_at(self, k: int) -> bool:
        """Whether the agents are sensed at step k: every step, or (drive mode) every command period."""
        return k % self.command_period == 0

    def commands_due_at(self, k: int) -> bool:
        """Whether step k starts a command period (its commands are on time or late): every step, or (drive
        mode) the drive lead after each sensing, and the first step (the commands an agent sends for it)."""
        return (k - self.lead) % self.command_period == 0 or k == self.first_step

    def _on_alive(self, key: str, alive: bool, heard_at: float) -> None:
        joint = self.agent_keys.get(key)
        if joint is None:
            return
        if not alive:
            log.warning(
                "plant: agent %d lost (its liveliness token vanished); its last command is held %s",
                joint,
                "(no command timeout: --cmd-timeout 0)"
                if self.cmd_timeout is None
                else f"until it is {self.cmd_timeout} steps old, then the brakes engage",
            )
        with self.count_lock:
            self.events.append(AgentTokenEvent(joint, alive, self.sim.k, heard_at))

    def _on_wrench(self, msg: Message) -> bool:
        if self.rejections.bad_stamp(msg):
            return False
        try:
            w = decode_wrench(msg.payload, self.cfg.max_force_n, self.cfg.max_torque_nm)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        force, torque = np.array(w.force), np.array(w.torque)
        if w.k is None:
            self.pending_wrench = (force, torque)
        elif w.k < self.sim.k:  # named a step already integrated: from the next one, counted
            self.late_pushes += 1
            log.warning("plant: a push for step %d came at step %d; applied from this step", w.k, self.sim.k)
            self.pending_wrench = (force, torque)
        elif len(self.scheduled_pushes) >= MAX_SCHEDULED_PUSHES:
            self.rejections.reject(msg.key, f"{MAX_SCHEDULED_PUSHES} pushes already wait for their steps")
            return False
        else:
            self.scheduled_pushes.append((w.k, force, torque))
        return True

    def _on_step_limit(self, msg: Message) -> bool:
        try:
            limit = decode_step_limit(msg.payload)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        self.step_limit = None if limit.through is None else limit
        self.step_limit_heard = time.monotonic()
        return True

    def held_at(self, k: int) -> bool:
        """Lockstep: whether a client's step limit keeps the plant from running step k now.

        It does while k is beyond the limit, or the push sent before the limit has not come through yet.
        A limit not renewed for STEP_LIMIT_LEASE_S lapses (counted, logged): a client that died does not
        hold the arm for good.
        """
        limit = self.step_limit
        if limit is None:
            return False
        assert limit.through is not None
        through_link = self.bus.passed(self.keys.plant_wrench)  # the newest push's stamp that came (None: none)
        push_missing = limit.push_k is not None and (through_link is None or through_link < limit.push_k)
        if not (push_missing or k > limit.through):
            return False
        if time.monotonic() - self.step_limit_heard > STEP_LIMIT_LEASE_S:
            self.step_limit = None
            self.step_limit_lapses += 1
            log.warning(
                "plant: held at step %d by a step limit not renewed for %.0f s; running on", k, STEP_LIMIT_LEASE_S
            )
            return False
        return True

    # --- one step ------------------------------------------------------------------------------

    def publish_sensing(self, to_agents: bool = True) -> None:
        """Each joint's sensing to its agent (unless ``to_agents`` is False), and every state period the state."""
        sim = self.sim
        k, t = sim.k, sim.t
        state = k % self.cfg.state_period_steps == 0
        if not (to_agents or state or self.record is not None):
            return
        q, dq, tau = sim.sense()
        if to_agents:
            brake = self.braked
            payloads = [
                encode_sense(Sense(k, t, float(q[i]), float(dq[i]), float(tau[i]), brake)) for i in range(self.n)
            ]
            self.current_sense = payloads
            for pub, payload in zip(self.pub_sense, payloads, strict=True):
                pub.put(payload, stamp=k)
        if state:
            self.pub_state.put(encode_state(k, t, q.tolist(), dq.tolist(), self.wrench_applied.tolist()), stamp=k)
            pos, quat = sim.ee_pose()
            self.pub_ee.put(encode_ee(k, t, pos.tolist(), quat.tolist()), stamp=k)
            if self.pub_contact is not None:
                wrench, depth, contacts = sim.contact()
                self.pub_contact.put(
                    encode_contact(
                        ContactState(
                            k,
                            t,
                            (float(wrench[0]), float(wrench[1]), float(wrench[2])),
                            (float(wrench[3]), float(wrench[4]), float(wrench[5])),
                            tuple(depth.tolist()),
                            contacts,
                        )
                    ),
                    stamp=k,
                )
        if self.record is not None:
            self.trace.append(np.concatenate([[k], q, dq, tau]))

    def commands_through(self, k: int) -> list[int]:
        """Joints whose command for step k has not gone through its link yet (lockstep waits on these)."""
        out = []
        for i, key in enumerate(self.cmd_keys):
            p = self.bus.passed(key)
            if p is None or p < k:
                out.append(i)
        return out

    def integrate(self) -> None:
        """Integrate step k with each joint's newest command; count the joints whose command is older."""
        k = self.sim.k
        if self.drive_mode:
            self._promote_drive_commands(k)
        # a command period starts: each joint's command is on time or late
        if (k - self.lead) % self.command_period == 0:
            with self.count_lock:
                for i in range(self.n):
                    on_time = self.u_step[i] >= k
                    self.command_periods[i] += 1
                    self.recent_on_time[i].append(on_time)
                    if not on_time:
                        self.late_commands[i] += 1
                        self.late_streak[i] += 1
                        self.longest_late_streak[i] = max(self.longest_late_streak[i], self.late_streak[i])
                    else:
                        self.late_streak[i] = 0
        # A command's age: steps since the end of the period it was computed for, or since the step (agent
        # mode); a delayed link makes every one older.
        slack = self.command_period - 1
        oldest = max(0, k - min(self.u_step) - slack)  # the oldest command's age
        self.steady_steps = self.steady_steps + 1 if oldest <= self.steady_age else 0
        if self.safe_stop is None:
            if self.lost_brake is None and self.cmd_timeout is not None:
                if oldest > self.cmd_timeout:
                    lost = [i for i in range(self.n) if k - self.u_step[i] - slack > self.cmd_timeout]
                    self._engage_lost_brake(k, lost, "lost command")
            elif (
                self.lost_brake is not None
                and self.steady_steps >= self.release_steps
                and min(self.u_step) >= self.lost_brake.step
            ):  # every joint has sent one since
                self._release_lost_brake(k)
        if self.pending_wrench is not None:
            self.sim.set_wrench(*self.pending_wrench)
            self.pending_wrench = None
        if self.scheduled_pushes:
            due = [p for p in self.scheduled_pushes if p[0] <= k]
            if due:
                self.scheduled_pushes = [p for p in self.scheduled_pushes if p[0] > k]
                self.sim.set_wrench(*sorted(due, key=lambda p: p[0])[-1][1:])  # latest step named; last in
        self.wrench_applied = self.sim.wrench.copy()
        if self.safe_stop is None and self.velocity_limits is not None:
            violation = velocity_violation(k, self.sim.data.qvel, self.velocity_limits)
            if violation is not None:
                self.safe_stop = violation
                self.hold_u = self.sim.engage_brakes(BRAKE_DAMPING)
                log.warning(
                    "plant: SAFE STOP at step %d: joint %d at %.3f rad/s, beyond its limit %.3f rad/s; "
                    "every brake is on and commands are no longer applied (start a new plant to release)",
                    k,
                    violation.joint,
                    violation.velocity,
                    violation.limit,
                )
        if self.braked:
            self.braked_steps += 1
        if self.drive_mode:
            self._run_drives(k)
        self.sim.step(self.hold_u if self.braked else self.u)

    def _run_drives(self, k: int) -> None:
        """Drive mode: every joint's drive on its own sensors and the command in force (none yet: no torque)."""
        q, dq, tau = self.sim.sense()
        braked = self.braked
        for i, (drive, cmd) in enumerate(zip(self.drives, self.drive_cmd, strict=True)):
            self.u[i] = 0.0 if cmd is None else drive.step(cmd, k, float(q[i]), float(dq[i]), float(tau[i]), braked)

    def _engage_lost_brake(self, k: int, joints: list[int], reason: str) -> None:
        self.hold_u = self.sim.engage_brakes(BRAKE_DAMPING)
        self.lost_brake = LostBrake(reason, k, tuple(joints))
        self.steady_steps = 0
        with self.count_lock:
            self.events.append(BrakeEvent(reason, k, tuple(joints), time.monotonic()))
        if reason == "start":
            log.info(
                "plant: starting with every brake on, until every joint's commands flow for %d steps",
                self.release_steps,
            )
        elif reason == "resumed":
            log.warning(
                "plant: resuming at step %d with every brake on, until every joint's commands flow for %d steps",
                k,
                self.release_steps,
            )
        else:
            log.warning(
                "plant: step %d: the newest command of joint(s) %s is more than %d steps old: every brake "
                "is on, commands are not applied until every joint's flow again for %d steps",
                k,
                joints,
                self.cmd_timeout,
                self.release_steps,
            )

    def _release_lost_brake(self, k: int) -> None:
        assert self.lost_brake is not None
        self.sim.release_brakes()
        held = k - self.lost_brake.step
        with self.count_lock:
            self.events.append(ReleaseEvent(k, held, time.monotonic()))
        log.warning(
            "plant: step %d: every joint's commands have flowed for %d steps: brakes released after %d steps",
            k,
            self.release_steps,
            held,
        )
        self.lost_brake = None

    def save_record(self) -> None:
        if self.record is not None and self.trace:
            np.save(self.record, np.array(self.trace))
