"""One joint agent's logic with no I/O: what it needs at step k, and its command.

Lockstep semantics, all counted in control steps k (see docs/design.md):
- the agent publishes its own angle at every k with k % R == 0 (R = decoupler period);
- at a step k with (k - L) % R == 0 and k >= L (L = peer latency) it refreshes its
  held copy of every peer's angle with the sample published at step k - L, and
  holds it until the next refresh; before the first refresh it holds the start posture at rest;
  with ``peer_hold`` "first" a held angle is carried forward with its velocity
  to the current step, with "second" angle and velocity with its acceleration too;
- the orchestrator's row with k_apply = k is required at every k % S == 0, k > 0
  (S = schedule period); rows with k_apply <= k are applied in order.
So the data each step uses are fixed by k alone, whatever the wall clock does.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from dic_common.config import SystemConfig
from dic_common.errors import WireError
from dic_common.wire import Angle, Command, GainRow, Sense
from joint_agent.control_law import (
    extrapolate_peer,
    extrapolate_peer_velocity,
    filtered_acceleration,
    impedance_torque,
    inertia_torque,
    moving_equilibrium,
    torque_loop,
)


@dataclass(frozen=True)
class Need:
    """Something the agent must receive before it can compute step k."""

    kind: str  # "gains" or "angle"
    step: int  # k_apply for gains, the sample step for angles
    joint: int  # whose (own index for gains)

    def describe(self) -> str:
        if self.kind == "gains":
            return f"gain row for step {self.step}"
        return f"angle of joint {self.joint} from step {self.step}"


class AgentCore:
    """State of agent ``joint``: held peer angles, gain rows, torque-loop integral."""

    def __init__(
        self,
        cfg: SystemConfig,
        joint: int,
        gravity: Callable[[Sequence[float]], float],
        u_max: float,
    ) -> None:
        self.cfg = cfg
        self.joint = joint
        self.n = len(cfg.q0)
        self.gravity = gravity
        self.u_max = u_max
        self.R = cfg.decoupler_period_steps
        self.S = cfg.schedule_period_steps
        self.L = cfg.peer_latency_steps
        self.q = list(cfg.start_posture)
        self.dq = [0.0] * self.n
        self.ddq = [0.0] * self.n  # own: filtered estimate; peers: as last received
        self.last_own_dq: float | None = None
        # Last peer sample: angle [rad], velocity [rad/s], its step; self.q/self.dq hold what step k uses.
        self.held_q = list(cfg.start_posture)
        self.held_k = [0] * self.n
        self.hold = cfg.peer_hold
        self.held_dq = [0.0] * self.n
        self.row: GainRow | None = None
        self.pending: list[GainRow] = []
        self.samples: dict[int, dict[int, Angle]] = {j: {} for j in range(self.n) if j != joint}
        self.integral = 0.0
        self.stale_peer_steps = 0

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

    def offer_angle(self, peer: int, angle: Angle, current_k: int | None = None) -> None:
        """File a peer's angle sample (peer != own joint).

        Raises WireError for a sample too far ahead of ``current_k`` (the last step
        computed) to be real in lockstep, so a bogus one can neither be used
        nor grow the buffer.
        """
        if current_k is not None and angle.k > current_k + self.R + self.L:
            raise WireError(f"angle of joint {peer} for step {angle.k}, too far ahead of step {current_k}")
        buf = self.samples.get(peer)
        if buf is not None:
            buf[angle.k] = angle

    # --- what step k needs -----------------------------------------------------------

    def peer_sample_step(self, k: int) -> int | None:
        """Step of the peer samples refreshed at k, or None if k is no refresh step."""
        s = k - self.L
        return s if s >= 0 and s % self.R == 0 else None

    def needs(self, k: int) -> list[Need]:
        """What is still missing to compute step k (empty when ready)."""
        missing: list[Need] = []
        has_apply_k = any(r.k_apply == k for r in self.pending) or (
            self.row is not None and self.row.k_apply == k)
        if self.row is None and not any(r.k_apply <= k for r in self.pending):
            missing.append(Need("gains", k, self.joint))
        elif k > 0 and k % self.S == 0 and not has_apply_k:
            missing.append(Need("gains", k, self.joint))
        s = self.peer_sample_step(k)
        if s is not None:
            missing.extend(Need("angle", s, j) for j, buf in self.samples.items() if s not in buf)
        return missing

    # --- one control step ------------------------------------------------------------

    def step(self, sense: Sense, allow_missing: bool = False) -> tuple[Command, Angle | None]:
        """Compute step ``sense.k``: the command, and the angle to publish if it is due.

        ``allow_missing`` proceeds with held values when a need was not met in
        time (counted in ``stale_peer_steps``); the row must be there regardless.
        """
        k = sense.k
        while self.pending and self.pending[0].k_apply <= k:
            self.row = self.pending.pop(0)
        row = self.row
        if row is None:
            raise RuntimeError(f"joint {self.joint} has no gain row at step {k}")
        s = self.peer_sample_step(k)
        if s is not None:
            for j, buf in self.samples.items():
                sample = buf.get(s)
                if sample is None:
                    if not allow_missing:
                        raise RuntimeError(f"joint {self.joint}: angle of joint {j} from step {s} missing")
                    self.stale_peer_steps += 1
                    continue
                self.held_q[j], self.held_dq[j], self.held_k[j] = sample.q, sample.dq, sample.k
                self.ddq[j] = sample.ddq
                for old in [old for old in buf if old <= s]:
                    del buf[old]
        i = self.joint
        for j in self.samples:
            # A sample older than a refresh should be (a peer missed, allow_missing) is not carried
            # further: extrapolation stops at the age a sample has just before the next refresh.
            age = min(k - self.held_k[j], self.R + self.L) * self.cfg.dt
            if self.hold == "second":
                self.q[j] = extrapolate_peer(self.held_q[j], self.held_dq[j], age, self.ddq[j])
                self.dq[j] = extrapolate_peer_velocity(self.held_dq[j], self.ddq[j], age)
            elif self.hold == "first":
                self.q[j] = extrapolate_peer(self.held_q[j], self.held_dq[j], age)
                self.dq[j] = self.held_dq[j]
            else:
                self.q[j], self.dq[j] = self.held_q[j], self.held_dq[j]
        self.q[i], self.dq[i] = sense.q, sense.dq
        if self.last_own_dq is not None:
            self.ddq[i] = filtered_acceleration(self.ddq[i], sense.dq, self.last_own_dq, self.cfg.dt,
                                                self.cfg.acceleration_filter_s)
        self.last_own_dq = sense.dq
        q_d: Sequence[float] = row.q_d
        dq_d: Sequence[float] | None = None
        if any(row.dq_d):
            age = (k - row.k_apply) * self.cfg.dt  # a moving equilibrium, carried forward until the next row
            q_d = moving_equilibrium(row.q_d, row.dq_d, age)
            dq_d = row.dq_d
        tau_cmd = impedance_torque(i, row.stiffness_row, row.damping_row, q_d, self.q, self.dq,
                                   row.decoupler, dq_d) + self.gravity(self.q)
        if any(row.inertia_row):
            tau_cmd += inertia_torque(i, row.inertia_row, self.ddq, row.decoupler)
        u, self.integral = torque_loop(tau_cmd, sense.tau, self.integral, self.cfg.dt,
                                       self.cfg.torque_kp, self.cfg.torque_ki_per_s, self.u_max)
        angle = Angle(k, sense.t, sense.q, sense.dq, self.ddq[i]) if k % self.R == 0 else None
        return Command(k, sense.t, u), angle
