"""Stability of the distributed loop against link delays: the arm linearized at q0, in discrete time.

The closed loop of docs/design.md, linearized about a rest posture q0 (no
Coulomb friction, no saturation), stepped at the control period T:

- plant, per joint: M ddq = a - B_v dq - G dq_pos, the actuator's torque a a
  first-order lag (time constant tau_a) of the command u, held over each
  control period (zero-order hold, discretized exactly); G = dg/dq is the
  gravity torque's derivative at q0; the torque sensor reads a - B_v dq;
- agent i at step k: its own angle, velocity and sensor torque from step
  k - d_s (its sensing link's delay), its peers' angles and velocities from the
  sample they sent at step T(k) = R floor((k - D) / R), D = max(L, d_a) (sent
  every R steps, usable L steps after sending and d_a steps late on the angle
  links), which holds their sensing of step T(k) - d_s, held flat (zero-order)
  or carried forward with its velocity (first order);
  tau_cmd = K_ii (-dq_i) - B_ii dq_i + sum_{j != i} [K_ij (-q_j) - B_ij dq_j]
            + sum_j G_ij q_j (gravity compensation on the agent's estimates),
  the torque loop u = tau_cmd + k_p e + k_i I, I += e T, e = tau_cmd - tau_s;
- the plant applies the command computed d_c steps earlier (the command link).

The loop is periodic with period R steps (the decoupler's sample-and-hold), so
it is stable iff the spectral radius of its monodromy matrix (R one-step maps
multiplied) is below 1. Growth rate [1/s] = ln(radius) / (R T). This module builds the one-step maps of
the agent split; coupler.drive_delay_margin those of the drive split; coupler.loop_stability picks one and
multiplies them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import expm


@dataclass(frozen=True)
class LinearArm:
    """The arm at rest at q0.

    Attributes:
        M: Joint inertia with rotor inertia [kg m^2], shape (n, n).
        G: Derivative of the gravity torque g(q) (M ddq + g = tau) at q0 [N m/rad], shape (n, n).
        viscous: Joint viscous friction B_v [N m s/rad], shape (n,).
        actuator_lag_s: Actuator time constant tau_a [s]; 0 for an ideal actuator (a = u).
        contact_K: A surface pressed at the tip, in joint space [N m/rad], shape (n, n): J_c^T n k_w n^T J_c
            (coupler/contact.py); it acts on the links, so neither the torque sensors nor the gravity
            compensation see it. None: no contact.
        contact_B: Its damping, J_c^T n b_w n^T J_c [N m s/rad], shape (n, n); None: none.
    """

    M: np.ndarray
    G: np.ndarray
    viscous: np.ndarray
    actuator_lag_s: float
    contact_K: np.ndarray | None = None
    contact_B: np.ndarray | None = None

    @property
    def stiffness(self) -> np.ndarray:
        """What pulls the links back besides the actuators, G + contact_K [N m/rad], shape (n, n)."""
        return self.G if self.contact_K is None else self.G + self.contact_K

    @property
    def link_damping(self) -> np.ndarray:
        """The joints' viscous friction and the contact's damping, diag(B_v) + contact_B [N m s/rad], (n, n)."""
        Bv = np.diag(self.viscous)
        return Bv if self.contact_B is None else Bv + self.contact_B

    @property
    def n(self) -> int:
        return self.M.shape[0]


@dataclass(frozen=True)
class Loop:
    """The control loop and its links.

    Attributes:
        K: Joint stiffness K_theta [N m/rad], shape (n, n).
        B: Joint damping B_theta [N m s/rad], shape (n, n).
        decoupler: Whether the off-diagonal terms act.
        dt: Control period T [s].
        decoupler_period: R [steps].
        peer_latency: L [steps], the lockstep minimum on the angle links.
        angle_delay: d_a [steps] on every angle link.
        sense_delay: d_s [steps] on every joint's sensing link.
        cmd_delay: d_c [steps] on every joint's command link.
        torque_kp: Torque-loop proportional gain [-].
        torque_ki_per_s: Torque-loop integral gain [1/s].
        peer_hold: "zero" or "first".
        gravity_compensation: Whether agents add g(q_hat) (linearized: G q_hat).
        physics_substeps: 0: the plant discretized exactly (zero-order hold); N > 0: as MuJoCo steps it,
            N substeps per control period of semi-implicit Euler with implicit joint damping and an
            Euler-integrated actuator filter whose force is the activation before the substep.
        pd_loop: "agent" (this module's loop) or "drive" (the PD in the drives, the agents at the
            decoupler rate: coupler/drive_delay_margin.py; there the sense and cmd delays act on the
            agents' once-a-period sensing and drive commands, not on the drives' own loop).
        drive_lead: "drive": steps D from a sensing to the step its command applies at; 0: R.
    """

    K: np.ndarray
    B: np.ndarray
    decoupler: bool
    dt: float
    decoupler_period: int
    peer_latency: int = 1
    angle_delay: int = 0
    sense_delay: int = 0
    cmd_delay: int = 0
    torque_kp: float = 2.0
    torque_ki_per_s: float = 1000.0
    peer_hold: str = "zero"
    gravity_compensation: bool = True
    physics_substeps: int = 0
    pd_loop: str = "agent"
    drive_lead: int = 0


def substep_matrices(arm: LinearArm, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One physics substep h [s] as MuJoCo takes it (implicitfast, filter actuator), x = (q, dq, a):
    x' = A1 x + B1 u + E1 tau, u the actuators' command and tau a joint torque acting on the links [N m].

    Per substep: (M + h B_v) (v' - v) = h (a - B_v v - G q + tau); q' = q + h v'; a' = a + h (u - a) / tau_a.
    A contact adds - contact_K q - contact_B v, explicitly (MuJoCo's constraint force of the substep's state).
    Shapes (3n, 3n), (3n, n), (3n, n).
    """
    n = arm.n
    W = np.linalg.solve(arm.M + h * np.diag(arm.viscous), np.eye(n)) * h  # (M + h B)^-1 h
    A1 = np.zeros((3 * n, 3 * n))
    B1 = np.zeros((3 * n, n))
    E1 = np.zeros((3 * n, n))
    # v' = v + W (a - B v - G q + tau)
    A1[n : 2 * n, :n] = -W @ arm.stiffness
    A1[n : 2 * n, n : 2 * n] = np.eye(n) - W @ arm.link_damping
    A1[n : 2 * n, 2 * n :] = W
    E1[n : 2 * n] = W
    # q' = q + h v'
    A1[:n] = h * A1[n : 2 * n]
    A1[:n, :n] += np.eye(n)
    E1[:n] = h * W
    # a' = a + h (u - a) / tau
    A1[2 * n :, 2 * n :] = np.eye(n) * (1.0 - h / arm.actuator_lag_s)
    B1[2 * n :] = np.eye(n) * (h / arm.actuator_lag_s)
    return A1, B1, E1


def _plant_substeps(arm: LinearArm, dt: float, substeps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plant over one control period as MuJoCo integrates it: ``substeps`` of ``substep_matrices``."""
    n = arm.n
    A1, B1, _ = substep_matrices(arm, dt / substeps)
    A, B = np.eye(3 * n), np.zeros((3 * n, n))
    for _ in range(substeps):
        A, B = A1 @ A, A1 @ B + B1
    return A, B, np.diag(arm.viscous)


def sensor_map(n: int, Bv: np.ndarray) -> np.ndarray:
    """The sensors y = (q, dq, tau_s) of the plant state x = (q, dq, a), tau_s = a - B_v dq: shape (3n, 3n)."""
    Cy = np.zeros((3 * n, 3 * n))
    Cy[: 2 * n, : 2 * n] = np.eye(2 * n)
    Cy[2 * n :, n : 2 * n] = -Bv
    Cy[2 * n :, 2 * n :] = np.eye(n)
    return Cy


def split_gains(arm: LinearArm, loop: Loop) -> tuple[np.ndarray, ...]:
    """(K_d, B_d, K_o, B_o, G_d, G_o): the diagonals of K_theta, B_theta and G, and the rest (each (n, n)).

    The off-diagonal K and B are zero without the decoupler, G's parts zero without gravity compensation.
    """
    n = arm.n
    Kd, Bd = np.diag(np.diag(loop.K)), np.diag(np.diag(loop.B))
    Ko, Bo = (loop.K - Kd, loop.B - Bd) if loop.decoupler else (np.zeros((n, n)), np.zeros((n, n)))
    Gd = np.diag(np.diag(arm.G)) if loop.gravity_compensation else np.zeros((n, n))
    Go = (arm.G - Gd) if loop.gravity_compensation else np.zeros((n, n))
    return Kd, Bd, Ko, Bo, Gd, Go


def plant_step(arm: LinearArm, loop: Loop) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The plant over one control period, x' = A x + B u (x = (q, dq, a)), and its joint damping diag(B_v)."""
    if loop.physics_substeps > 0 and arm.actuator_lag_s > 0:
        return _plant_substeps(arm, loop.dt, loop.physics_substeps)
    return _plant_zoh(arm, loop.dt)


def _plant_zoh(arm: LinearArm, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plant over one control period with the command held: x' = A x + B u, x = (q, dq, a); C: sensor torque."""
    n = arm.n
    Minv = np.linalg.inv(arm.M)
    Bv = np.diag(arm.viscous)
    if arm.actuator_lag_s > 0:
        Ac = np.zeros((3 * n, 3 * n))
        Ac[:n, n : 2 * n] = np.eye(n)
        Ac[n : 2 * n, :n] = -Minv @ arm.stiffness
        Ac[n : 2 * n, n : 2 * n] = -Minv @ arm.link_damping
        Ac[n : 2 * n, 2 * n :] = Minv
        Ac[2 * n :, 2 * n :] = -np.eye(n) / arm.actuator_lag_s
        Bc = np.zeros((3 * n, n))
        Bc[2 * n :] = np.eye(n) / arm.actuator_lag_s
    else:  # ideal actuator: a = u, kept as a state equal to the last command
        Ac = np.zeros((3 * n, 3 * n))
        Ac[:n, n : 2 * n] = np.eye(n)
        Ac[n : 2 * n, :n] = -Minv @ arm.stiffness
        Ac[n : 2 * n, n : 2 * n] = -Minv @ arm.link_damping
        Bc = np.zeros((3 * n, n))
        Bc[n : 2 * n] = Minv
    big = np.zeros((4 * n, 4 * n))
    big[: 3 * n, : 3 * n] = Ac * dt
    big[: 3 * n, 3 * n :] = Bc * dt
    E = expm(big)
    A, Bd = E[: 3 * n, : 3 * n], E[: 3 * n, 3 * n :]
    if arm.actuator_lag_s <= 0:
        A[2 * n :] = 0.0
        Bd[2 * n :] = np.eye(n)  # the sensor then reads the held command
    return A, Bd, Bv


class _Layout:
    """Offsets of the pieces of the augmented state."""

    def __init__(self, n: int, loop: Loop) -> None:
        R = loop.decoupler_period
        self.D = max(loop.peer_latency, loop.angle_delay)
        # Samples kept: those sent at the last m multiples of R before the current step.
        self.m = (self.D + R - 1) // R + 1
        self.n = n
        sizes = [
            ("x", 3 * n),
            ("I", n),
            ("hs", 3 * n * loop.sense_delay),
            ("hc", n * loop.cmd_delay),
            ("P", 2 * n * self.m),
        ]
        self.at: dict[str, slice] = {}
        off = 0
        for name, size in sizes:
            self.at[name] = slice(off, off + size)
            off += size
        self.size = off


def step_matrices(arm: LinearArm, loop: Loop) -> list[np.ndarray]:
    """The R one-step maps z(k+1) = A_p z(k), p = k mod R, of the augmented state (see the module doc)."""
    if loop.peer_hold not in ("zero", "first"):
        raise ValueError(f"peer_hold {loop.peer_hold!r} has no linear model here; valid: zero, first")
    n, R, dt = arm.n, loop.decoupler_period, loop.dt
    lay = _Layout(n, loop)
    at = lay.at
    Ap, Bp, Bv = plant_step(arm, loop)
    Cy = sensor_map(n, Bv)
    Kd, Bd, Ko, Bo, Gd, Go = split_gains(arm, loop)
    mats = []
    for p in range(R):
        A = np.zeros((lay.size, lay.size))
        # Own sensing y_own (3n rows, as a map from z): now, or d_s steps ago.
        own = np.zeros((3 * n, lay.size))
        if loop.sense_delay == 0:
            own[:, at["x"]] = Cy
        else:
            base = at["hs"].start + 3 * n * (loop.sense_delay - 1)
            own[:, base : base + 3 * n] = np.eye(3 * n)
        q_own, dq_own, ts_own = own[:n], own[n : 2 * n], own[2 * n :]
        # Peer sample used at phase p: sent at T(k) = R floor((k - D) / R), k = cR + p; index j in the buffer
        # P = [sample sent at the last multiple of R <= k - 1, the one before, ...].
        k = p + R * lay.m  # any period; only k mod R matters
        t_k = R * ((k - lay.D) // R)
        t_1 = R * ((k - 1) // R)
        j = (t_1 - t_k) // R
        base = at["P"].start + 2 * n * j
        q_peer = np.zeros((n, lay.size))
        dq_peer = np.zeros((n, lay.size))
        q_peer[:, base : base + n] = np.eye(n)
        dq_peer[:, base + n : base + 2 * n] = np.eye(n)
        if loop.peer_hold == "first":
            age = (k - (t_k - loop.sense_delay)) * dt
            q_peer = q_peer + age * dq_peer
        tau_cmd = -Kd @ q_own - Bd @ dq_own - Ko @ q_peer - Bo @ dq_peer + Gd @ q_own + Go @ q_peer
        e = tau_cmd - ts_own
        I_row = np.zeros((n, lay.size))
        I_row[:, at["I"]] = np.eye(n)
        I_new = I_row + dt * e
        u = tau_cmd + loop.torque_kp * e + loop.torque_ki_per_s * I_new
        # Without an integral gain the integral feeds nothing back: keep it at 0 (not a marginal mode).
        A[at["I"]] = I_new if loop.torque_ki_per_s != 0 else 0.0
        # Command applied: now, or d_c steps ago (history of computed commands).
        if loop.cmd_delay == 0:
            u_applied = u
        else:
            base_c = at["hc"].start + n * (loop.cmd_delay - 1)
            u_applied = np.zeros((n, lay.size))
            u_applied[:, base_c : base_c + n] = np.eye(n)
            hc = at["hc"]
            A[hc.start : hc.start + n] = u
            A[hc.start + n : hc.stop, hc.start : hc.stop - n] = np.eye(n * (loop.cmd_delay - 1))
        x = at["x"]
        A[x, x] = Ap
        A[x] += Bp @ u_applied
        if loop.sense_delay > 0:
            hs = at["hs"]
            A[hs.start : hs.start + 3 * n, x] = Cy
            A[hs.start + 3 * n : hs.stop, hs.start : hs.stop - 3 * n] = np.eye(3 * n * (loop.sense_delay - 1))
        P = at["P"]
        if p == 0:  # this step sends a sample: the agents' newest own angle and velocity
            A[P.start : P.start + n] = q_own
            A[P.start + n : P.start + 2 * n] = dq_own
            A[P.start + 2 * n : P.stop, P.start : P.stop - 2 * n] = np.eye(2 * n * (lay.m - 1))
        else:
            A[P, P] = np.eye(P.stop - P.start)
        mats.append(A)
    return mats


def single_joint_radius(mass: float, stiffness: float, damping: float, dt: float, delay_steps: int) -> float:
    """Closed form for one joint: a mass with PD control whose command is applied d steps late.

    With the command held over each period (zero-order hold) the mass's position
    and velocity obey p' = p + T v + T^2/(2m) u, v' = v + T/m u, and u(k) =
    -K p(k - d) - B v(k - d); the characteristic polynomial is
    z^d (z - 1)^2 + (K T^2 / 2m)(z + 1) + (B T / m)(z - 1).

    Args:
        mass: m [kg m^2]. stiffness: K [N m/rad]. damping: B [N m s/rad]. dt: T [s].
        delay_steps: d [steps], >= 0.

    Returns:
        The largest root modulus; < 1 is stable.
    """
    T, m, K, B, d = dt, mass, stiffness, damping, delay_steps
    # Transfer from u to p: T^2 (z + 1) / (2 m (z - 1)^2); to v: T / (m (z - 1)).
    # 1 + z^-d [K T^2 (z+1) / (2m (z-1)^2) + B T / (m (z-1))] = 0, times z^d (z - 1)^2:
    poly = np.polymul(np.array([1.0] + [0.0] * d), np.polymul([1.0, -1.0], [1.0, -1.0]))
    pd = np.polyadd(np.polymul([K * T * T / (2 * m)], [1.0, 1.0]), np.polymul([B * T / m], [1.0, -1.0]))
    poly = np.polyadd(poly, pd)
    return float(np.max(np.abs(np.roots(poly))))
