"""The per-joint control law, as pure functions (paper eqs. 8, 10, 25).

Sign convention: Z_theta maps a joint displacement to a restoring torque,
tau = K_theta (theta_d - theta) - B_theta theta_dot (a spring pulling back to
theta_d and a damper on velocity, the desired velocity being zero). The paper
writes tau = Z theta for the deflection theta = theta_d - theta of eq. 10;
both say the same thing. Joint i's share is its row of Z_theta: the diagonal
term is its PD loop, the off-diagonal terms the decoupler (eq. 25).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple


def impedance_torque(
    joint: int,
    stiffness_row: Sequence[float],
    damping_row: Sequence[float],
    q_d: Sequence[float],
    q: Sequence[float],
    dq: Sequence[float],
    decoupler: bool,
    dq_d: Sequence[float] | None = None,
) -> float:
    """Torque [N m] of joint ``joint`` from its row of Z_theta.

    Args:
        joint: Index i of this joint.
        stiffness_row: Row i of K_theta [N m/rad], shape (n,).
        damping_row: Row i of B_theta [N m s/rad], shape (n,).
        q_d: Equilibrium posture [rad], shape (n,).
        q: Posture [rad], shape (n,): own joint fresh, peers as last received.
        dq: Joint velocities [rad/s], shape (n,), likewise.
        decoupler: If False only the diagonal (PD) term is applied.
        dq_d: Velocity of the equilibrium [rad/s], shape (n,) (eq. 10's theta_dot_d);
            None for a fixed equilibrium.

    Returns:
        sum_j K_ij (q_d,j - q_j) + B_ij (dq_d,j - dq_j) over j = i, or over all j with the decoupler.
    """
    v_d = dq_d if dq_d is not None else (0.0,) * len(q)
    tau = stiffness_row[joint] * (q_d[joint] - q[joint]) + damping_row[joint] * (v_d[joint] - dq[joint])
    if decoupler:
        tau += decoupler_torque(joint, stiffness_row, damping_row, q_d, q, dq, dq_d)
    return tau


def decoupler_torque(
    joint: int,
    stiffness_row: Sequence[float],
    damping_row: Sequence[float],
    q_d: Sequence[float],
    q: Sequence[float],
    dq: Sequence[float],
    dq_d: Sequence[float] | None = None,
) -> float:
    """The decoupler's torque [N m] on joint ``joint`` (eq. 8's second term): its row's off-diagonal terms.

    Args as impedance_torque. Returns sum over j != i of K_ij (q_d,j - q_j) + B_ij (dq_d,j - dq_j).
    """
    v_d = dq_d if dq_d is not None else (0.0,) * len(q)
    tau = 0.0
    for j in range(len(q)):
        if j != joint:
            tau += stiffness_row[j] * (q_d[j] - q[j]) + damping_row[j] * (v_d[j] - dq[j])
    return tau


class TorqueLoopOutput(NamedTuple):
    """Result of one inner-loop step: actuator input u [N m] and the new integral [N m s]."""

    u: float
    integral: float


def torque_loop(
    tau_cmd: float,
    tau_meas: float,
    integral: float,
    dt: float,
    kp: float,
    ki_per_s: float,
    u_max: float,
) -> TorqueLoopOutput:
    """Inner torque loop on the co-located torque sensor (the paper's minor loop).

    u = tau_cmd + kp e + ki integral(e), e = tau_cmd - tau_meas. The feedforward
    makes it exact for an ideal actuator; the integral removes friction and gain
    errors in steady state. The integral is frozen while u saturates (anti-windup).

    Args:
        tau_cmd: Torque the impedance law asks of the joint [N m].
        tau_meas: Torque measured by the joint's sensor [N m].
        integral: Integral of the error so far [N m s].
        dt: Control period [s].
        kp: Proportional gain [-].
        ki_per_s: Integral gain [1/s].
        u_max: Actuator torque limit [N m].
    """
    error = tau_cmd - tau_meas
    new_integral = integral + error * dt
    u = tau_cmd + kp * error + ki_per_s * new_integral
    if abs(u) > u_max:
        new_integral = integral
        u = tau_cmd + kp * error + ki_per_s * integral
        u = max(-u_max, min(u_max, u))
    return TorqueLoopOutput(u, new_integral)


def rate_limited(value: float, previous: float | None, max_step: float | None) -> float:
    """``value`` moved at most ``max_step`` away from ``previous`` (None for either: unchanged).

    The desired joint torque's rate limit of franka_ros (saturateTorqueRate: 1 N m per
    1 ms step), applied to the impedance law's output before the inner torque loop,
    as the robot's own torque controller sits after it there.
    """
    if previous is None or max_step is None:
        return value
    return max(previous - max_step, min(previous + max_step, value))


def limit_torque(q: float, limits: tuple[float, float] | None, margin: float, stiffness: float) -> float:
    """A one-sided spring [N m] that pushes joint angle q [rad] back inside its limits less ``margin`` [rad].

    Zero within (low + margin, high - margin); ``stiffness`` [N m/rad] beyond. No limits: zero.
    """
    if limits is None:
        return 0.0
    lo, hi = limits[0] + margin, limits[1] - margin
    if q > hi:
        return -stiffness * (q - hi)
    if q < lo:
        return stiffness * (lo - q)
    return 0.0


def clamp_to_limits(q_d: Sequence[float], limits: Sequence[tuple[float, float] | None], margin: float) -> list[float]:
    """Each equilibrium angle q_d [rad] moved inside its joint's limits less ``margin`` [rad]."""
    out = []
    for q, lim in zip(q_d, limits, strict=True):
        out.append(q if lim is None else max(lim[0] + margin, min(lim[1] - margin, q)))
    return out


def extrapolate_peer(q_sample: float, dq_sample: float, age_s: float, ddq_sample: float = 0.0) -> float:
    """A peer's angle [rad] carried forward from a sample ``age_s`` seconds old.

    q + dq age (first-order hold), + ddq age^2 / 2 when the sampled
    acceleration [rad/s^2] is given (second order). The decoupler refreshes peer
    angles only every decoupler period; holding them flat (zero-order hold)
    delays the off-diagonal terms by about half a period plus the latency.
    Extrapolating removes most of that delay at no extra traffic.
    """
    return q_sample + dq_sample * age_s + 0.5 * ddq_sample * age_s * age_s


def extrapolate_peer_velocity(dq_sample: float, ddq_sample: float, age_s: float) -> float:
    """A peer's velocity [rad/s] carried forward with its sampled acceleration (second-order hold)."""
    return dq_sample + ddq_sample * age_s


def moving_equilibrium(q_d: Sequence[float], dq_d: Sequence[float], age_s: float) -> list[float]:
    """Equilibrium [rad] ``age_s`` seconds after its row applied, moving at dq_d [rad/s]."""
    return [qd + vd * age_s for qd, vd in zip(q_d, dq_d, strict=True)]


def inertia_torque(joint: int, inertia_row: Sequence[float], ddq: Sequence[float], decoupler: bool) -> float:
    """Torque [N m] of joint ``joint``'s row of the added inertia M_theta = J^T M_x J (eq. 18).

    Args:
        joint: Index i of this joint.
        inertia_row: Row i of M_theta [kg m^2], shape (n,).
        ddq: Joint accelerations [rad/s^2], shape (n,): own estimate fresh, peers as last received.
        decoupler: If False only the diagonal term is applied.

    Returns:
        -sum_j M_ij ddq_j over j = i, or over all j with the decoupler: the torque
        that makes the arm feel M_x more at the tip.
    """
    tau = -inertia_row[joint] * ddq[joint]
    if decoupler:
        for j in range(len(ddq)):
            if j != joint:
                tau -= inertia_row[j] * ddq[j]
    return tau


def filtered_acceleration(previous: float, dq: float, dq_previous: float, dt: float, tau_s: float) -> float:
    """Joint acceleration estimate [rad/s^2]: the velocity's backward difference, low-passed.

    First-order filter with time constant ``tau_s`` [s] on (dq - dq_previous) / dt:
    a_k = a_{k-1} + dt / (tau_s + dt) * ((dq - dq_previous) / dt - a_{k-1}).
    """
    raw = (dq - dq_previous) / dt
    return previous + dt / (tau_s + dt) * (raw - previous)
