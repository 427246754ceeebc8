"""A joint's servo drive: the fast loop beside the joint, toward the newest drive command.

The paper (section 6) sets each joint's diagonal term of Z_theta with an analog
PD controller and computes only the cross-coupling digitally, at 100 Hz; modern
drives do the same (a set-point, its velocity, kp, kd and a feed-forward torque).
A drive command (dicontrol.protocol.wire.DriveCommand) holds those five numbers and the
control step it applies from; every drive step (the control period dt) the drive
computes

    tau_d = kp (q_set(k) - q) + kd (dq_set - dq) + tau_ff + the joint-limit spring(q),

rate-limits tau_d, and tracks it with the inner torque loop on the co-located
torque sensor. q_set(k) = q_set + dq_set (k - k_cmd) dt, kept ``LIMIT_MARGIN``
inside the joint's limits.

This is the one place the joint's own loop is written. With ``--pd-loop agent``
the agent's process runs its Drive every control step on a command it computes
that same step; with ``--pd-loop drive`` the plant runs one Drive per joint (the
joint's electronics) and the agent sends a command every decoupler period.
"""

from __future__ import annotations

from dataclasses import dataclass

from dicontrol.config.system_config import SystemConfig
from dicontrol.protocol.wire import DriveCommand
from joint_agent.control_law import limit_torque, rate_limited, torque_loop

LIMIT_MARGIN = 0.1  # [rad] kept between an equilibrium (a set-point) and its joint's position limit


@dataclass(frozen=True)
class DriveParams:
    """What one joint's drive is built with.

    Attributes:
        dt: Drive period [s] (the control period).
        u_max: Actuator torque limit [N m].
        torque_kp: Inner torque loop's proportional gain [-].
        torque_ki_per_s: Inner torque loop's integral gain [1/s].
        rate_step: Largest change of the desired torque per drive step [N m]; None: no limit.
        limits: The joint's position limits (low, high) [rad]; None: none.
        limit_stiffness: Stiffness of the spring beyond the limits less the margin [N m/rad].
    """

    dt: float
    u_max: float
    torque_kp: float
    torque_ki_per_s: float
    rate_step: float | None
    limits: tuple[float, float] | None
    limit_stiffness: float

    @classmethod
    def from_config(cls, cfg: SystemConfig, u_max: float, limits: tuple[float, float] | None) -> DriveParams:
        """The drive of a joint with torque limit ``u_max`` [N m] and position ``limits`` [rad] under ``cfg``.

        The limit spring is the actuator's whole torque over the margin (u_max / LIMIT_MARGIN).
        """
        rate = cfg.torque_rate_limit_nm_per_s
        return cls(
            cfg.dt,
            u_max,
            cfg.torque_kp,
            cfg.torque_ki_per_s,
            None if rate is None else rate * cfg.dt,
            limits,
            u_max / LIMIT_MARGIN,
        )


def setpoint(cmd: DriveCommand, k: int, dt: float, limits: tuple[float, float] | None) -> float:
    """The set-point [rad] at control step ``k`` of a command applying from step ``cmd.k``.

    It moves at ``cmd.dq_set`` [rad/s] from ``cmd.q_set`` and is kept LIMIT_MARGIN inside ``limits``.
    """
    q = cmd.q_set if cmd.dq_set == 0.0 else cmd.q_set + cmd.dq_set * ((k - cmd.k) * dt)
    if limits is not None:
        q = max(limits[0] + LIMIT_MARGIN, min(limits[1] - LIMIT_MARGIN, q))
    return q


class Drive:
    """One joint's drive: the torque-rate limit's memory and the torque loop's integral."""

    def __init__(self, params: DriveParams) -> None:
        self.params = params
        self.integral = 0.0  # of the torque error [N m s]
        self.last_tau_d: float | None = None  # the previous desired torque [N m], for the rate limit

    def step(self, cmd: DriveCommand, k: int, q: float, dq: float, tau_meas: float, braked: bool) -> float:
        """Actuator input u [N m] for control step ``k`` from the command in force and the joint's sensors.

        Args:
            cmd: The newest drive command with ``cmd.k <= k``.
            k: Control step.
            q: Joint angle [rad]; dq: its velocity [rad/s]; tau_meas: the torque sensor [N m].
            braked: The brakes hold the joint: the desired torque alone, clamped, and the integral
                kept at zero so that nothing winds up meanwhile.
        """
        p = self.params
        q_set = setpoint(cmd, k, p.dt, p.limits)
        tau_d = cmd.kp * (q_set - q) + cmd.kd * (cmd.dq_set - dq) + cmd.tau_ff
        if p.limits is not None:
            tau_d += limit_torque(q, p.limits, LIMIT_MARGIN, p.limit_stiffness)
        tau_d = rate_limited(tau_d, self.last_tau_d, p.rate_step)
        self.last_tau_d = tau_d
        if braked:
            self.integral = 0.0
            return max(-p.u_max, min(p.u_max, tau_d))
        u, self.integral = torque_loop(tau_d, tau_meas, self.integral, p.dt, p.torque_kp, p.torque_ki_per_s, p.u_max)
        return u
