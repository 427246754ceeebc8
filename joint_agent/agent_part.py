"""Agent ``joint`` on a bus: its AgentCore, what it subscribes to and publishes, and its counters.

It reads only its own joint's sensing from the plant, its peers' angles from
the peers, and its gain row from the orchestrator; it publishes its command
every step and its angle at the decoupler rate. It never waits and never
reads a clock: its drivers (joint_agent/drivers.py) decide when a step runs.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from dataclasses import replace
from typing import Any

from dicontrol.bus.impaired_bus import delay_allowance_steps
from dicontrol.bus.interface import Bus, Message
from dicontrol.common.errors import ConfigError, WireError
from dicontrol.config.system_config import SystemConfig
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.mujoco_model import model_facts
from dicontrol.model.robots import get_robot
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.part_stats import (
    AgentEvent,
    AgentStats,
    PartTokenEvent,
    PeerTermsEvent,
    PeerTokenEvent,
    encode_stats,
    links_of,
    loop_timing,
    plain_extra,
    stats_to_map,
)
from dicontrol.protocol.wire import (
    Command,
    DriveCommand,
    Sense,
    decode_angle,
    decode_gains,
    decode_sense,
    encode_angle,
    encode_command,
    encode_drive,
    encode_external_torque,
)
from dicontrol.runtime.rejections import Rejections
from dicontrol.runtime.sender_lock import SWITCH_AFTER_S, SenderLock
from joint_agent.agent_core import AgentCore, Need
from joint_agent.drive import setpoint
from joint_agent.gravity import make_gravity

log = logging.getLogger("dic.agent")

EVENTS_KEPT = 100
MAX_PENDING_ROWS = 16  # gain rows waiting for their step; an orchestrator has at most two or three pending
DROP_REASONS = {
    "token": "its liveliness token vanished",
    "stale": "its newest angle is older than the peer timeout",
    "unseen": "not heard from since this agent joined",
}


class AgentPart:
    """Agent ``joint``: files what it receives, computes a step when its driver says so."""

    def __init__(self, bus: Bus, cfg: SystemConfig, joint: int) -> None:
        spec = get_robot(cfg.robot)
        if not 0 <= joint < spec.joints:
            raise ConfigError(f"joint {joint} does not exist on {cfg.robot}; valid: 0..{spec.joints - 1}")
        self.bus, self.cfg, self.joint = bus, cfg, joint
        self.name = f"agent{joint}"
        self.keys = Keys(cfg.arm)
        self.n = spec.joints
        # A held peer sample may be carried forward by as much as the angle links may delay it.
        allowance = delay_allowance_steps(cfg.impairment_rules, "angle", cfg.dt, spec.joints)
        self.core = AgentCore(
            cfg,
            joint,
            make_gravity(ArmModel(spec), joint),
            model_facts(spec).torque_limits[joint],
            allowance,
            model_facts(spec).joint_limits,
        )
        self.rejections = Rejections(self.name)
        # The one plant this agent takes sensing from, and the one orchestrator it takes rows from.
        # (another session's SWITCH_AFTER_S of valid messages in a row, with none from the one followed, is followed)
        self.plant_lock = SenderLock("plant", max(3, round(SWITCH_AFTER_S / (cfg.dt * cfg.command_period_steps))))
        self.orchestrator_lock = SenderLock(
            "orchestrator", max(3, round(SWITCH_AFTER_S / (cfg.dt * cfg.schedule_period_steps)))
        )
        # How far ahead of this agent's newest sensing a peer's angle may be: a decoupler period and the
        # latency, plus what delays this agent's own sensing: its sense link's impairments and, in real
        # time, its own lag behind the plant (a loaded machine: up to the command timeout, beyond which
        # the plant brakes anyway).
        lag = 0 if cfg.mode == "lockstep" else (cfg.cmd_timeout_steps or round(cfg.rate_hz))
        self.angle_ahead_steps = (
            cfg.decoupler_period_steps
            + cfg.peer_latency_steps
            + 1
            + lag
            + delay_allowance_steps(cfg.impairment_rules, "sense", cfg.dt, spec.joints)
        )
        self.sense_key = self.keys.sense(joint)
        self.newest_sense: Sense | None = None  # newest sensing delivered, computed or not
        self.last_cmd: Command | None = None
        self.last_tick = -1  # lockstep: the plant step last answered
        self.steps = 0  # commands computed from fresh sensing
        self.held_commands = 0  # lockstep steps answered with the previous command (no fresh sensing)
        self.decls: list[Any] = [
            bus.subscribe(self.sense_key, self._on_sense, hot=True),
            bus.subscribe(self.keys.gains(joint), self._on_gains),
        ]
        self.decls += [bus.subscribe(self.keys.angle(j), self._on_angle) for j in range(self.n) if j != joint]
        # --pd-loop drive: a drive command per decoupler period on the drive key, instead of a command per step.
        self.drive_mode = cfg.pd_loop == "drive"
        self.pub_cmd = bus.publisher(self.keys.drive(joint) if self.drive_mode else self.keys.cmd(joint))
        self.lead = cfg.drive_lead  # apply step - sensed step: 0, or the drive lead
        self.last_drive: DriveCommand | None = None
        self.drive_sent: list[int] = []  # the stamps the last drive command was sent with
        self.drive_stamp: int | None = None  # the newest stamp a drive command was sent with
        self.pub_angle = bus.publisher(self.keys.angle(joint))
        self.pub_basis_angle = bus.publisher(self.keys.basis_angle(joint))
        self.pub_external = bus.publisher(self.keys.external_torque(joint))
        self.decls.append(
            bus.serve(
                self.keys.stats(self.name), lambda key, _: [(key, encode_stats(self.stats()))], reads_payload=False
            )
        )
        self.extra_stats: dict[str, Any] = {}  # filled by the driver (loop timing)
        # What this agent saw of the other parts coming and going, with the monotonic time it saw it [s].
        self.events: deque[AgentEvent] = deque(maxlen=EVENTS_KEPT)
        self.alive_keys = {self.keys.alive(f"agent{j}"): j for j in range(self.n) if j != joint}
        self.plant_alive: bool | None = None

    def announce(self) -> None:
        """Declare the liveliness token, after every subscription: a peer seeing it knows we listen.

        From here on the others' tokens are watched: a peer's vanishing drops its decoupler terms at
        once (agent_core.PeerEvent), rather than only once its data is older than the peer timeout.
        """
        self.decls.append(self.bus.declare_token(self.keys.alive(self.name)))
        self.decls.append(self.bus.watch_alive(self.keys.alive("*"), self._on_alive))

    def _on_alive(self, key: str, alive: bool, heard_at: float) -> None:
        now = heard_at
        peer = self.alive_keys.get(key)
        if peer is not None:
            self.core.peer_token(peer, alive)
            if not alive:
                log.warning("agent %d: peer agent %d lost (its liveliness token vanished)", self.joint, peer)
            self.events.append(PeerTokenEvent(peer, alive, now))
        elif key == self.keys.alive("plant"):
            if not alive:
                log.warning(
                    "agent %d: the plant is lost: no sensing, so no commands, until a plant is back", self.joint
                )
            elif self.plant_alive is False:
                log.info("agent %d: a plant is back: following it", self.joint)
                self.drive_stamp = None  # what this agent sent went to the plant that died
            self.plant_alive = alive
            if alive:
                self.plant_lock.appeared()
            else:
                self.plant_lock.vanished()  # the plant started in its place is followed, not its late samples
            self.events.append(PartTokenEvent("plant_token", alive, now))
        elif key == self.keys.alive("orchestrator"):
            if not alive:
                log.warning(
                    "agent %d: the orchestrator is lost: the rows in force are kept until one is back", self.joint
                )
            if alive:
                self.orchestrator_lock.appeared()
            else:
                self.orchestrator_lock.vanished()
            self.events.append(PartTokenEvent("orchestrator_token", alive, now))

    def _report_peer_events(self) -> None:
        """Log and keep the peer transitions of the step just computed."""
        now = time.monotonic()
        for ev in self.core.peer_events:
            if ev.dropped:
                log.warning(
                    "agent %d: step %d drops peer %d's decoupler terms (%s); its own PD and torque loops go on",
                    self.joint,
                    ev.k,
                    ev.peer,
                    DROP_REASONS[ev.reason],
                )
            else:
                log.info(
                    "agent %d: step %d takes peer %d's decoupler terms back (fresh data again)",
                    self.joint,
                    ev.k,
                    ev.peer,
                )
            self.events.append(PeerTermsEvent("dropped" if ev.dropped else "restored", ev.peer, ev.k, ev.reason, now))
        self.core.peer_events.clear()

    def snapshot(self) -> dict[str, Any]:
        """The statistics' wire map (``stats()`` as `stats/agent<i>` answers it)."""
        return stats_to_map(self.stats())

    def stats(self) -> AgentStats:
        """This agent's statistics now (a query runs this on a transport thread while the driver steps)."""
        rejections = self.rejections.snapshot()
        extra = plain_extra(self.extra_stats)
        row = self.core.row
        core = self.core
        newest = core.last_sense  # read once: the driver thread replaces it as this (a query) runs
        dropped = dict(core.dropped)  # copied at once: the driver thread changes it
        now = newest.k if newest is not None else 0
        # Age of the peer data in use [ms]: how old each peer's sample is at this agent's newest step.
        peer_age_ms = {
            str(j): None if core.held_k[j] < 0 else (now - core.held_k[j]) * self.cfg.dt * 1e3 for j in core.samples
        }
        return AgentStats(
            part=rejections["part"],
            rejected=rejections["rejected"],
            last_reason=rejections["last_reason"],
            steps=self.steps,
            held_commands=self.held_commands,
            peer_age_ms=peer_age_ms,
            stale_peer_steps=self.core.stale_peer_steps,
            unseen_peer_steps=self.core.unseen_peer_steps,
            joined_at=self.core.joined_at,
            dropped_peers={str(j): r for j, r in dropped.items()},
            dropped_peer_steps={str(j): c for j, c in core.dropped_peer_steps.items()},
            peer_timeout_steps=core.peer_timeout_steps,
            braked_steps=core.braked_steps,
            newest_step=None if newest is None else newest.k,
            newest_q=None if newest is None else newest.q,
            events=tuple(self.events),
            gains_version=None if row is None else row.version,
            decoupler=None if row is None else row.decoupler,
            links=links_of(self.bus.counters()),
            plant_source=self.plant_lock.source,
            orchestrator_source=self.orchestrator_lock.source,
            second_senders={"plant": self.plant_lock.refused, "orchestrator": self.orchestrator_lock.refused},
            loop=loop_timing(extra),
            extra=extra,
        )

    def close(self) -> None:
        for d in self.decls:
            d.undeclare()
        self.pub_cmd.undeclare()
        self.pub_angle.undeclare()
        self.pub_basis_angle.undeclare()
        self.pub_external.undeclare()

    # --- handlers (driver thread) -------------------------------------------------------

    def _on_sense(self, msg: Message) -> bool:
        if self.rejections.bad_stamp(msg):
            return False
        try:
            sense = decode_sense(msg.payload)
        except Exception as exc:  # WireError, or a decoder bug: either way never applied
            self.rejections.reject_error(msg.key, exc)
            return False
        if msg.stamp is not None and msg.stamp != sense.k:
            self.rejections.reject(msg.key, f"sense for step {sense.k} stamped {msg.stamp}: not the plant's")
            return False
        through = self.bus.passed(self.sense_key)
        if msg.stamp is None and through is not None and sense.k > through:
            self.rejections.reject(msg.key, f"sense for step {sense.k} jumps ahead of the plant's step {through}")
            return False
        if not self._from_followed(msg, self.plant_lock):
            return False
        if self.newest_sense is None or sense.k > self.newest_sense.k:
            self.newest_sense = sense
        return True

    def _from_followed(self, msg: Message, lock: SenderLock) -> bool:
        """Whether a valid ``msg`` comes from the session ``lock`` follows; if not it is refused and counted, and a
        session not seen before is logged."""
        seen, switches = len(lock.others), lock.switches
        why = lock.check(msg.source)
        if lock.switches > switches:
            log.warning(
                "agent %d: %s: now following the %s of session %s (its messages alone came, %d in a row)",
                self.joint,
                msg.key,
                lock.role,
                lock.source,
                lock.switch_after,
            )
        if why is None:
            return True
        if len(lock.others) > seen:
            log.warning("agent %d: %s refused: %s", self.joint, msg.key, why)
        self.rejections.reject(msg.key, why)
        return False

    def _on_gains(self, msg: Message) -> bool:
        if self.rejections.bad_stamp(msg):
            return False
        try:
            row = decode_gains(msg.payload, self.n, self.joint)
            through = self.bus.passed(self.sense_key)  # the plant's newest step seen here
            if through is not None and row.k_apply > through + self.core.lead + self.core.schedule_period:
                raise WireError(
                    f"gain row for step {row.k_apply}, too far ahead of the plant's step {through} "
                    f"(an orchestrator's rows apply at most {self.core.lead} steps after the "
                    "posture they come from)"
                )
            if len(self.core.pending) >= MAX_PENDING_ROWS:
                raise WireError(f"gain row for step {row.k_apply}: {MAX_PENDING_ROWS} rows are waiting already")
            if not self._from_followed(msg, self.orchestrator_lock):
                return False
            self.core.offer_row(row)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        return True

    def _on_angle(self, msg: Message) -> bool:
        if self.rejections.bad_stamp(msg):
            return False
        try:
            peer = int(msg.key.split("/")[-2])
            angle = decode_angle(msg.payload)
            through = self.bus.passed(self.sense_key) or 0  # the plant's newest step seen here
            sent = angle.k if msg.stamp is None else msg.stamp
            if max(angle.k, sent) > through + self.angle_ahead_steps:
                raise WireError(
                    f"angle of joint {peer} for step {max(angle.k, sent)}, more than "
                    f"{self.angle_ahead_steps} steps ahead of the plant's step {through} seen here"
                )
            self.core.offer_angle(peer, angle, msg.stamp)
        except Exception as exc:
            self.rejections.reject_error(msg.key, exc)
            return False
        return True

    def fetch_rows(self, timeout_s: float = 1.0) -> None:
        """A late or restarted agent asks the orchestrator for its current rows (in force and next)."""
        for reply in self.bus.query(self.keys.gains(self.joint), timeout_s=timeout_s):
            self._on_gains(reply)

    # --- lockstep ---------------------------------------------------------------------------

    def tick(self) -> int | None:
        """The plant step whose sensing has reached this agent (delivered, or held/dropped by an impairment)."""
        return self.bus.passed(self.sense_key)

    def unmet(self, k: int) -> list[Need]:
        """Needs of lockstep step k not met: neither received nor gone through the link (dropped or delayed).

        In drive mode they are the needs of the command computed at k, which applies from k + R."""
        out = []
        for need in self.core.needs(k + self.lead):
            key = self.keys.gains(self.joint) if need.kind == "gains" else self.keys.angle(need.joint)
            passed = self.bus.passed(key)
            if need.kind == "gains" and need.step == 0:
                out.append(need)  # no row at all: nothing can be computed without one
            elif passed is None or passed < need.step:
                out.append(need)
        return out

    def step_lockstep(self, k: int) -> None:
        """Answer plant step k: a command from the newest sensing, or the previous command if none is new.

        The angle is published every R plant steps, before the command (peers use it from k + 1).
        """
        sense = self.newest_sense
        fresh = sense is not None and (self.core.last_sense is None or sense.k > self.core.last_sense.k)
        if fresh:
            assert sense is not None
            cmd = self.core.step(sense)
            self.steps += 1
            if self.core.peer_events:
                self._report_peer_events()
        elif self.last_cmd is not None:
            cmd = self.last_cmd
            self.held_commands += 1
        else:
            cmd = Command(k, k * self.cfg.dt, 0.0)  # no sensing ever delivered: no torque
            self.held_commands += 1
        if k % self.core.decoupler_period == 0:
            self.publish_angle(k)
        self.pub_cmd.put(encode_command(cmd), stamp=k)
        self.last_cmd = cmd
        self.last_tick = k

    def resend(self) -> None:
        """The plant sensed the same step again (our command was lost or late): send it again."""
        if self.drive_mode:
            self.resend_drive()
        elif self.last_cmd is not None:
            self.pub_cmd.put(encode_command(self.last_cmd), stamp=self.last_tick)

    # --- drive mode (--pd-loop drive) ----------------------------------------------------------------

    def sensed(self, k: int) -> Sense | None:
        """Drive mode, on the plant's sensing of step k: take the newest own sensing, publish the angle.

        The angle goes out before this agent waits for its peers' (they wait for it too), stamped k.
        Returns the newest sensing delivered if it is fresh, else None (held: the last command is resent).
        """
        sense = self.newest_sense
        fresh = sense is not None and (self.core.last_sense is None or sense.k > self.core.last_sense.k)
        if fresh:
            assert sense is not None
            self.core.observe(sense)
        self.publish_angle(k)
        return sense if fresh else None

    def publish_angle(self, k: int) -> None:
        """The newest own angle, stamped k: to the peers, and at a basis step to the orchestrator as well; and,
        every estimate period, the own external torque to the orchestrator (its wrench estimate).

        The orchestrator computes gain rows from basis steps only; sending it no other angle spares it
        and the router nine messages in ten (at the default 100 Hz decoupler and 10 Hz schedule).
        """
        payload = encode_angle(self.core.own_angle())
        self.pub_angle.put(payload, stamp=k)
        if self.cfg.is_basis_step(k):
            self.pub_basis_angle.put(payload, stamp=k)
        E = self.cfg.estimate_period_steps
        if E is not None and k % E == 0:
            self.pub_external.put(encode_external_torque(self.core.external_torque()), stamp=k)

    def send_drive(self, k: int, sense: Sense | None) -> None:
        """Drive mode: the drive command computed at step k (from ``sense``, or the last one held) for k + D.

        If nothing this agent sent covers step k itself (at the start, after this agent or the plant
        started again), the same command goes out stamped k too, for the plant's step k. D: the drive lead.
        """
        apply = k + self.lead
        self.last_tick = k
        if sense is not None:
            cmd = self.core.drive_command(sense, apply)
            self.steps += 1
            if self.core.peer_events:
                self._report_peer_events()
        elif self.last_drive is not None:  # held: the last one, its set-point carried to where it applies now
            last = self.last_drive
            cmd = replace(
                last,
                k=apply,
                t=apply * self.cfg.dt,
                q_set=setpoint(last, apply, self.cfg.dt, self.core.limits[self.joint]),
            )
            self.held_commands += 1
        else:  # no sensing ever delivered (a delayed sensing link): hold the start posture
            cmd = self.core.start_command(apply)
            self.held_commands += 1
        payload = encode_drive(cmd)
        # The newest command sent is in force for a period from its stamp; if that does not reach step k
        # (nothing sent yet, or long ago), the plant's step k has no command of ours either.
        covered = self.drive_stamp is not None and self.drive_stamp + self.core.decoupler_period > k
        stamps = [apply] if covered else [k, apply]
        for stamp in stamps:
            self.pub_cmd.put(payload, stamp=stamp)
        self.last_drive, self.drive_sent, self.drive_stamp = cmd, stamps, apply

    def resend_drive(self) -> None:
        """The plant sensed the same step again (a drive command lost or late): send it again."""
        if self.last_drive is not None:
            payload = encode_drive(self.last_drive)
            for stamp in self.drive_sent:
                self.pub_cmd.put(payload, stamp=stamp)

    # --- real time ------------------------------------------------------------------------------

    def step_realtime(self) -> bool:
        """Compute from the newest sensing if it is newer than the last computed; False if there is none."""
        sense = self.newest_sense
        if sense is None or not self.core.has_gains(sense.k):
            return False
        if self.core.last_sense is not None and sense.k <= self.core.last_sense.k:
            return False
        cmd = self.core.step(sense)
        self.steps += 1
        if self.core.peer_events:
            self._report_peer_events()
        if sense.k % self.core.decoupler_period == 0:
            self.publish_angle(sense.k)
        self.pub_cmd.put(encode_command(cmd), stamp=sense.k)
        self.last_cmd = cmd
        return True
