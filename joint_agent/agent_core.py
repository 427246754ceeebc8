"""One joint agent's logic with no I/O and no clock: what step k needs, and its command.

Everything is counted in the plant's control steps k (see docs/design.md):
- the agent's angle is published every R steps (R = decoupler period), stamped
  with the step it was sent at; it carries the step of the sensing it was
  measured at (the same, unless the agent's own sensing is delayed);
- at step k the decoupler uses, for each peer, the newest sample received whose
  sending step s satisfies s + L <= k (L = the lockstep peer latency, 1 step), and
  holds it until a newer one; before the first it holds the start posture at rest.
  With ``peer_hold`` "first" a held angle is carried forward with its velocity,
  with "second" angle and velocity with its acceleration too;
- gain rows apply in (k_apply, version) order once k >= k_apply.

What a lockstep step must wait for is ``needs(k)``; whether a need has been met
by a message that an impairment dropped or delays is for the caller to decide
(it sees the bus), so this class never waits and never looks at a clock.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from dicontrol.config.system_config import SystemConfig
from dicontrol.protocol.wire import Angle, Command, DriveCommand, ExternalTorque, GainRow, Sense
from joint_agent.control_law import (
    clamp_to_limits,
    decoupler_torque,
    extrapolate_peer,
    extrapolate_peer_velocity,
    filtered_acceleration,
    inertia_torque,
    moving_equilibrium,
)
from joint_agent.drive import LIMIT_MARGIN, Drive, DriveParams


@dataclass(frozen=True)
class Need:
    """Something a lockstep step waits for: the message stamped ``step`` (or later) from ``joint``."""

    kind: str  # "gains" (stamped with its basis step) or "angle" (stamped with its sample step)
    step: int
    joint: int  # whose: own index for gains

    def describe(self) -> str:
        if self.kind == "gains":
            return f"gain row computed at step {self.step}"
        return f"angle of joint {self.joint} from step {self.step}"


@dataclass(frozen=True)
class PeerEvent:
    """A peer's decoupler terms dropped (``dropped``) or taken back at step k, and why they were dropped.

    Reasons: "token" (its liveliness token vanished), "stale" (its newest angle is older than the
    peer timeout), "unseen" (not heard from since this agent joined mid-run).
    """

    k: int
    peer: int
    dropped: bool
    reason: str


__all__ = ["LIMIT_MARGIN", "AgentCore", "Need", "PeerEvent"]


class AgentCore:
    """State of agent ``joint``: received peer samples, gain rows, torque-loop integral."""

    def __init__(
        self,
        cfg: SystemConfig,
        joint: int,
        gravity: Callable[[Sequence[float]], float],
        u_max: float,
        peer_delay_allowance_steps: int = 0,
        joint_limits: Sequence[tuple[float, float] | None] | None = None,
    ) -> None:
        self.cfg = cfg
        self.joint = joint
        self.n = len(cfg.q0)
        self.gravity = gravity
        self.u_max = u_max
        self.decoupler_period = cfg.decoupler_period_steps  # R [steps]: a peer's angle comes every R steps
        self.schedule_period = cfg.schedule_period_steps
        # Steps k below are those a command applies at. With the PD in the drive a command computed from
        # the sensing of step s applies from s + D (D = cfg.drive_lead, R by default), and uses the peers'
        # angles of step s: a latency of D.
        self.drive_mode = cfg.pd_loop == "drive"
        self.command_period = cfg.command_period_steps  # steps between two commands: 1, or R in drive mode
        # [steps] from the sensing a peer sample is of to the first command step that may use it
        self.sample_latency = cfg.drive_lead if self.drive_mode else cfg.peer_latency_steps
        self.first_step = self.sample_latency if self.drive_mode else 0  # the first step a command of a run applies at
        self.lead = cfg.schedule_lead_steps
        # Extrapolation stops at the age a sample has just before its successor is due.
        self.max_age_steps = self.decoupler_period + self.sample_latency + peer_delay_allowance_steps
        # Drive mode: a command's feed-forward is held over the command period it applies to, so peers are carried
        # forward to the middle of them (the time that makes a linear extrapolation's error least on average).
        self.horizon_steps = (self.command_period - 1) / 2
        self.q = list(cfg.start_posture)
        self.dq = [0.0] * self.n
        self.ddq = [0.0] * self.n  # own: filtered estimate; peers: as last received
        self.last_own_dq: float | None = None
        self.last_sense: Sense | None = None
        # Last peer sample used: angle [rad], velocity [rad/s], its step; self.q/self.dq hold what step k uses.
        self.held_q = list(cfg.start_posture)
        self.held_k = [-1] * self.n  # sensing step of the sample held; -1: none yet (the start posture at rest)
        self.held_sent = [-1] * self.n  # step it was sent at
        self.hold = cfg.peer_hold
        self.held_dq = [0.0] * self.n
        self.row: GainRow | None = None
        self.pending: list[GainRow] = []
        self.samples: dict[int, dict[int, Angle]] = {j: {} for j in range(self.n) if j != joint}
        # Joint position limits [rad]: equilibria are kept LIMIT_MARGIN inside them, and beyond that margin
        # the drive's spring of the actuator's whole torque over the margin pushes the own joint back.
        self.limits = list(joint_limits) if joint_limits is not None else [None] * self.n
        self.has_limits = any(lim is not None for lim in self.limits)
        # Worked out once per row and per equilibrium in force, not every step (_row_shape, _clamped).
        self._shape_of: GainRow | None = None
        self._shape = (False, False)
        self._clamp_of: Sequence[float] | None = None
        self._clamp: Sequence[float] = ()
        # The joint's own loop (PD, limit spring, torque-rate limit, torque loop): run here every step with
        # --pd-loop agent; with drive, the plant runs the same Drive class and this one stays idle.
        self.drive = Drive(DriveParams.from_config(cfg, u_max, self.limits[joint]))
        # dic set changes move set_filter_per_step of the way per control step; per command, P of those.
        self.set_filter = 1.0 - (1.0 - cfg.set_filter_per_step) ** self.command_period
        self.joined_at: int | None = None  # the first step this agent computed or was asked about
        self.unseen_peer_steps = 0  # (step, peer) pairs computed without that peer's decoupler terms
        self.ramping = False  # reaching a dic set change through the filter
        self.in_use: tuple[Sequence[float], Sequence[float], Sequence[float]] | None = None
        self.stale_peer_steps = 0  # (step, peer) pairs whose decoupler used a sample older than scheduled
        # A peer is lost when its angle is older than this [steps]: never before a sample on schedule can be.
        self.peer_timeout_steps = max(round(cfg.peer_timeout_s / cfg.dt), self.max_age_steps + self.decoupler_period)
        self.token_lost: dict[int, int] = {}  # peer -> this agent's newest step when its token vanished
        self.dropped: dict[int, str] = {}  # peers whose decoupler terms are dropped now -> why
        self.dropped_peer_steps = {j: 0 for j in self.samples}  # steps computed without each peer's terms
        self.peer_events: list[PeerEvent] = []  # transitions, for the part to report and clear
        self.braked_steps = 0  # steps sensed with the plant's brakes on

    # --- inputs ------------------------------------------------------------------

    def offer_row(self, row: GainRow) -> None:
        """File a gain row; rows for steps before the one in force, or repeats, are ignored.

        Ordered by (k_apply, version), not by version alone: a restarted
        orchestrator counts versions from 1 again, and its rows must still apply.
        """
        if self.row is not None and (row.k_apply, row.version) <= (self.row.k_apply, self.row.version):
            return
        if any((p.k_apply, p.version) == (row.k_apply, row.version) for p in self.pending):
            return
        self.pending.append(row)
        self.pending.sort(key=lambda r: (r.k_apply, r.version))

    def offer_angle(self, peer: int, angle: Angle, sent_step: int | None = None) -> None:
        """File a peer's angle sample (peer != own joint) sent at ``sent_step`` (default: its own step).

        Older than the one in use: ignored.
        """
        sent = angle.k if sent_step is None else sent_step
        buf = self.samples.get(peer)
        if buf is not None and sent > self.held_sent[peer]:
            buf[sent] = angle

    def peer_token(self, peer: int, alive: bool) -> None:
        """A peer's liveliness token vanished (or appeared). Vanished: its terms are dropped from the next
        step until a sample it sent after this moment arrives; appearing changes nothing by itself."""
        if not alive and peer in self.samples:
            self.token_lost[peer] = self.last_sense.k if self.last_sense is not None else -1

    def _drop_reason(self, j: int, k: int, joined: int) -> str | None:
        """Why peer j's decoupler terms are dropped at step k, or None when its data is fresh.

        Freshness counts from the step a sample was sent at, not the step it was sensed at: a peer
        whose own sensing link is delayed still sends on schedule. Before a peer's first sample, the
        start of the run counts as its last one (the start posture at rest is used until then).
        """
        if self.held_k[j] < 0 and joined > self.first_step:
            return "unseen"
        lost = self.token_lost.get(j)
        if lost is not None and self.held_sent[j] <= lost:
            return "token"
        if k - max(self.held_sent[j], 0) > self.peer_timeout_steps:
            return "stale"
        return None

    # --- what step k needs -----------------------------------------------------------

    def scheduled_sample_step(self, k: int) -> int | None:
        """Step of the newest peer sample that step k should use, or None before the first."""
        s = k - self.sample_latency
        return None if s < 0 else (s // self.decoupler_period) * self.decoupler_period

    def has_sample(self, peer: int, step: int) -> bool:
        return self.held_sent[peer] >= step or any(s >= step for s in self.samples[peer])

    def has_row_for(self, k: int) -> bool:
        return (self.row is not None and self.row.k_apply == k) or any(r.k_apply == k for r in self.pending)

    def needs(self, k: int) -> list[Need]:
        """What has not been received that step k should use (empty when ready)."""
        missing: list[Need] = []
        if self.row is None and not any(r.k_apply <= k for r in self.pending):
            missing.append(Need("gains", 0, self.joint))
        elif (
            (m := (k // self.schedule_period) * self.schedule_period) > 0
            and m > k - self.command_period
            and not self.has_row_for(m)
        ):
            # a row applies within this command's first period (at k itself, unless the drive lead is short)
            missing.append(Need("gains", m - self.lead, self.joint))
        joined = self._joined(k)
        s = self.scheduled_sample_step(k)
        # Joined mid-run (a restarted agent): the peers sent the samples up to the step it joined at
        # before it listened; they cannot come, and waiting for them would only stall the arm.
        # (joined is a step commands apply at; the samples are of sensing steps, the lead earlier in drive mode)
        if s is not None and not (joined > self.first_step and s <= joined - self.first_step):
            missing.extend(Need("angle", s, j) for j in self.samples if not self.has_sample(j, s))
        return missing

    def _joined(self, k: int) -> int:
        """The step this agent joined at: the first it was asked about (0 unless it started mid-run)."""
        if self.joined_at is None:
            self.joined_at = k
        return self.joined_at

    def has_gains(self, k: int) -> bool:
        """Whether a row can be in force at step k (without one no command can be computed)."""
        return self.row is not None or any(r.k_apply <= k for r in self.pending)

    # --- one control step ------------------------------------------------------------

    def _refresh_peers(self, k: int) -> None:
        expected = self.scheduled_sample_step(k)
        latency = self.sample_latency
        for j, buf in self.samples.items():
            usable = [s for s in buf if s + latency <= k] if buf else None
            if usable:
                s = max(usable)
                sample = buf[s]
                self.held_q[j], self.held_dq[j], self.held_k[j] = sample.q, sample.dq, sample.k
                self.held_sent[j] = s
                self.ddq[j] = sample.ddq
                for old in [old for old in buf if old <= s]:
                    del buf[old]
            if expected is not None and self.held_sent[j] < expected:
                self.stale_peer_steps += self.command_period

    @property
    def integral(self) -> float:
        """The own drive's torque-loop integral [N m s] (``--pd-loop agent``)."""
        return self.drive.integral

    @property
    def last_tau_cmd(self) -> float | None:
        """The own drive's previous desired torque [N m] (``--pd-loop agent``)."""
        return self.drive.last_tau_d

    def step(self, sense: Sense) -> Command:
        """The command for the sensing of step ``sense.k`` (``--pd-loop agent``): the drive run here at once.

        Raises RuntimeError if no row was ever received.
        """
        setp = self.drive_command(sense, sense.k)
        return Command(sense.k, sense.t, self.drive.step(setp, sense.k, sense.q, sense.dq, sense.tau, sense.brake))

    def observe(self, sense: Sense) -> None:
        """Take the own joint's sensing: its angle, velocity and acceleration estimate (own_angle).

        The acceleration is the velocity's difference over the sensings' interval (a step, or a
        decoupler period in drive mode), low-passed. drive_command observes a sensing it has not seen.
        """
        i, last = self.joint, self.last_sense
        if self.last_own_dq is not None and last is not None and sense.k > last.k:
            interval = (sense.k - last.k) * self.cfg.dt
            self.ddq[i] = filtered_acceleration(
                self.ddq[i], sense.dq, self.last_own_dq, interval, self.cfg.acceleration_filter_s
            )
        self.last_own_dq = sense.dq
        self.last_sense = sense
        self.q[i], self.dq[i] = sense.q, sense.dq

    def drive_command(self, sense: Sense, k: int) -> DriveCommand:
        """Set-point, gains and feed-forward for step ``k`` from the own sensing ``sense`` and the peers held.

        The diagonal of the row in force at k is the drive's PD (kp, kd toward the own equilibrium
        angle, moving at its velocity); the decoupler's off-diagonal terms, gravity and the inertia
        row's terms are the feed-forward. Raises RuntimeError if no row was ever received.
        """
        while self.pending and self.pending[0].k_apply <= k:
            new = self.pending.pop(0)
            if self.row is not None and new.set_count != self.row.set_count:
                self.ramping = True  # a dic set change: reached by the filter, from the values in use
            self.row = new
        row = self.row
        if row is None:
            raise RuntimeError(f"joint {self.joint} has no gain row at step {k}")
        k_row, b_row, q_d_row = self._in_use(row)
        self._refresh_peers(k)
        i = self.joint
        hold, q, dq, held_q, held_dq = self.hold, self.q, self.dq, self.held_q, self.held_dq
        if hold == "zero":
            for j in self.samples:
                q[j], dq[j] = held_q[j], held_dq[j]
        else:
            dt, max_age, horizon, held_k, ddq = (
                self.cfg.dt,
                self.max_age_steps,
                self.horizon_steps,
                self.held_k,
                self.ddq,
            )
            for j in self.samples:
                age = (min(k - held_k[j], max_age) + horizon) * dt
                if hold == "second":
                    q[j] = extrapolate_peer(held_q[j], held_dq[j], age, ddq[j])
                    dq[j] = extrapolate_peer_velocity(held_dq[j], ddq[j], age)
                else:
                    q[j] = extrapolate_peer(held_q[j], held_dq[j], age)
                    dq[j] = held_dq[j]
        if self.last_sense is None or sense.k > self.last_sense.k:
            self.observe(sense)
        self.q[i], self.dq[i] = sense.q, sense.dq
        q_d: Sequence[float] = q_d_row
        dq_d: Sequence[float] | None = None
        moving, inertia = self._row_shape(row)
        if moving:
            age = (k - row.k_apply) * self.cfg.dt  # a moving equilibrium, carried forward until the next row
            q_d = moving_equilibrium(q_d_row, row.dq_d, age)
            dq_d = row.dq_d
            if self.has_limits:
                q_d = clamp_to_limits(q_d, self.limits, LIMIT_MARGIN)
        elif self.has_limits:
            q_d = self._clamped(q_d_row)
        joined = self._joined(k)
        for j in self.samples:
            # A lost peer (or one not heard from since this agent joined mid-run): its decoupler terms
            # are dropped, its angle taken at the equilibrium; this joint's own PD and torque loops go on.
            reason = self._drop_reason(j, k, joined)
            was = self.dropped.get(j)
            if reason != was:
                if reason is None:
                    del self.dropped[j]
                    self.peer_events.append(PeerEvent(k, j, False, was or ""))
                else:
                    self.dropped[j] = reason
                    if was is None:
                        self.peer_events.append(PeerEvent(k, j, True, reason))
            if reason is not None:
                self.q[j] = q_d[j]
                self.dq[j] = dq_d[j] if dq_d is not None else 0.0
                self.dropped_peer_steps[j] += self.command_period
                if reason == "unseen":
                    self.unseen_peer_steps += self.command_period
        tau_ff = self.gravity(self.q)
        if row.decoupler:
            tau_ff += decoupler_torque(i, k_row, b_row, q_d, self.q, self.dq, dq_d)
        if inertia:
            tau_ff += inertia_torque(i, row.inertia_row, self.ddq, row.decoupler)
        if sense.brake:
            self.braked_steps += self.command_period
        return DriveCommand(
            k,
            sense.t + (k - sense.k) * self.cfg.dt,
            q_d[i],
            0.0 if dq_d is None else dq_d[i],
            k_row[i],
            b_row[i],
            tau_ff,
        )

    def _row_shape(self, row: GainRow) -> tuple[bool, bool]:
        """Whether ``row``'s equilibrium moves (any dq_d) and whether it adds inertia (any inertia_row term),
        worked out once per row."""
        if self._shape_of is not row:
            self._shape_of, self._shape = row, (any(row.dq_d), any(row.inertia_row))
        return self._shape

    def _clamped(self, q_d: Sequence[float]) -> Sequence[float]:
        """clamp_to_limits(q_d, ...) of a fixed equilibrium, worked out once per equilibrium (the same sequence
        object step after step, while a row is in force and no set is ramping)."""
        if self._clamp_of is not q_d:
            self._clamp_of, self._clamp = q_d, tuple(clamp_to_limits(q_d, self.limits, LIMIT_MARGIN))
        return self._clamp

    def start_command(self, k: int) -> DriveCommand:
        """Drive mode, before any sensing has come (a delayed sensing link): hold the start posture.

        The set-point is the own joint's start angle at rest, the gains the diagonal of the first row
        (none yet: zero), the feed-forward gravity at the start posture. Observes nothing.
        """
        row = self.row if self.row is not None else (self.pending[0] if self.pending else None)
        i = self.joint
        kp, kd = (row.stiffness_row[i], row.damping_row[i]) if row is not None else (0.0, 0.0)
        q = list(self.cfg.start_posture)
        return DriveCommand(k, k * self.cfg.dt, q[i], 0.0, kp, kd, self.gravity(q))

    def _in_use(self, row: GainRow) -> tuple[Sequence[float], Sequence[float], Sequence[float]]:
        """Stiffness row, damping row and equilibrium this step uses: the row's, or on the way to them.

        After a ``dic set`` change each value moves ``set_filter_per_step`` of the way per step
        (franka_ros's first-order filter), until within 1e-9 (relative) of the row's; then the
        row's own values, exactly.
        """
        target = (row.stiffness_row, row.damping_row, row.q_d)
        if not self.ramping or self.in_use is None:
            self.ramping = False
            self.in_use = target
            return target
        a = self.set_filter
        k_use, b_use, q_use = (
            [u + a * (t - u) for u, t in zip(use, goal, strict=True)]
            for use, goal in zip(self.in_use, target, strict=True)
        )
        moved: tuple[Sequence[float], Sequence[float], Sequence[float]] = (k_use, b_use, q_use)
        if all(
            abs(t - u) <= 1e-9 * (1.0 + abs(t))
            for use, goal in zip(moved, target, strict=True)
            for u, t in zip(use, goal, strict=True)
        ):
            self.ramping = False
            moved = target
        self.in_use = moved
        return moved

    def external_torque(self) -> ExternalTorque:
        """The own joint's external torque at the newest sensing: the model's gravity torque at the posture held
        (own angle, peers' as the decoupler holds them) minus the torque sensor's reading [N m] (quasi-static).

        Before any sensing: zero at the start posture, as step 0.
        """
        s = self.last_sense
        if s is None:
            return ExternalTorque(0, 0.0, self.cfg.start_posture[self.joint], 0.0)
        return ExternalTorque(s.k, s.t, s.q, self.gravity(self.q) - s.tau)

    def own_angle(self) -> Angle:
        """This joint's newest sample (step, time, angle, velocity, acceleration).

        Before any sensing has been delivered: the start posture at rest, as step 0.
        """
        s = self.last_sense
        if s is None:
            return Angle(0, 0.0, self.cfg.start_posture[self.joint], 0.0, 0.0)
        return Angle(s.k, s.t, s.q, s.dq, self.ddq[self.joint])
