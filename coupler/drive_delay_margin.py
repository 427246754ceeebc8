"""The linearized loop with each joint's PD in its drive (``--pd-loop drive``), in discrete time.

As coupler/delay_margin.py (the arm at rest at q0, no Coulomb friction, no
saturation, stepped at the control period T), with the paper's split:

- the drive of joint i at every step k, on its own sensors, with no link:
  tau_d = -K_ii q_i - B_ii dq_i + f_i, the torque loop u = tau_d + k_p e + k_i I,
  I += e T, e = tau_d - tau_s, u applied at once;
- the agent at each period's first step s = cR (its one sensing a period):
  f = sum_{j != i} [-K_ij q_j - B_ij dq_j] + sum_j G_ij q_j (the decoupler and the
  gravity compensation), from its own sensing of boundary b = R floor((s - d_s)/R)
  (its sensing link's delay d_s) and its peers' angles of the sample they sent at
  T = R floor((s - d_a)/R) (the angle links' delay d_a: usable once arrived, the
  same step at best), which hold their sensing of R floor((T - d_s)/R); held
  flat or carried forward with their velocity to s + D + (R - 1)/2, the middle of
  the steps the feed-forward is held over;
- f applies from s + D + d_c (D the drive lead, R by default; d_c the drive-command link's delay)
  until a newer one.

The state: the plant x = (q, dq, a), the drives' integrals I, the sensings of the
last boundaries S (angle and velocity of every joint) and the feed-forwards of the
last boundaries F. The loop is periodic with period R; it is stable iff the
spectral radius of the monodromy (R one-step maps multiplied) is below 1.
"""

from __future__ import annotations

import numpy as np

from coupler.delay_margin import LinearArm, Loop, plant_step, sensor_map, split_gains


def _ceil_div(a: int, b: int) -> int:
    return -(-a // b)


def drive_step_matrices(arm: LinearArm, loop: Loop) -> list[np.ndarray]:
    """The R one-step maps z(k+1) = A_p z(k), p = k mod R, of the drive split's state (module doc)."""
    if loop.peer_hold not in ("zero", "first"):
        raise ValueError(f"peer_hold {loop.peer_hold!r} has no linear model here; valid: zero, first")
    n, R, dt = arm.n, loop.decoupler_period, loop.dt
    d_a, d_s, d_c = loop.angle_delay, loop.sense_delay, loop.cmd_delay
    D = loop.drive_lead or R
    if not 1 <= D <= R:
        raise ValueError(f"drive_lead {loop.drive_lead} must be from 1 to the decoupler period {R}")
    ms = _ceil_div(d_a, R) + _ceil_div(d_s, R) + 2  # boundary sensings kept
    mf = 2 + _ceil_div(d_c, R)  # boundary feed-forwards kept
    at = {"x": slice(0, 3 * n), "I": slice(3 * n, 4 * n), "S": slice(4 * n, 4 * n + 2 * n * ms)}
    at["F"] = slice(at["S"].stop, at["S"].stop + n * mf)
    size = at["F"].stop
    Ap, Bp, Bv = plant_step(arm, loop)
    Cy = sensor_map(n, Bv)
    Kd, Bd, Ko, Bo, Gd, Go = split_gains(arm, loop)

    def boundary(i: int, after_shift: bool) -> tuple[np.ndarray, np.ndarray]:
        """Rows giving the sensing (q, dq) of the boundary ``i`` periods back, as maps from z(k)."""
        q, dq = np.zeros((n, size)), np.zeros((n, size))
        if after_shift and i == 0:  # the sensing of this very step
            q[:, at["x"]], dq[:, at["x"]] = Cy[:n], Cy[n : 2 * n]
            return q, dq
        j = i - 1 if after_shift else i
        base = at["S"].start + 2 * n * j
        q[:, base : base + n] = np.eye(n)
        dq[:, base + n : base + 2 * n] = np.eye(n)
        return q, dq

    mats = []
    for p in range(R):
        A = np.zeros((size, size))
        k = p + R * (ms + mf)  # any period: only k mod R matters
        if p == 0:
            # The plant senses the agents: S shifts in this step's sensing; each agent computes its feed-forward.
            S = at["S"]
            A[S.start : S.start + n, at["x"]] = Cy[:n]
            A[S.start + n : S.start + 2 * n, at["x"]] = Cy[n : 2 * n]
            A[S.start + 2 * n : S.stop, S.start : S.stop - 2 * n] = np.eye(2 * n * (ms - 1))
            s = k
            b = R * ((s - d_s) // R)  # the agent's own sensing
            t_sent = R * ((s - d_a) // R)  # the peers' sample, sent then
            b_peer = R * ((t_sent - d_s) // R)  # holding their sensing of this boundary
            q_own, _ = boundary((s - b) // R, True)
            q_peer, dq_peer = boundary((s - b_peer) // R, True)
            if loop.peer_hold == "first":  # carried to the middle of the R steps the feed-forward is held over
                q_peer = q_peer + (s + D + (R - 1) / 2 - b_peer) * dt * dq_peer
            f_new = Gd @ q_own + (-Ko @ q_peer - Bo @ dq_peer + Go @ q_peer)
            F = at["F"]
            A[F.start : F.start + n] = f_new
            A[F.start + n : F.stop, F.start : F.stop - n] = np.eye(n * (mf - 1))
        else:
            A[at["S"], at["S"]] = np.eye(at["S"].stop - at["S"].start)
            A[at["F"], at["F"]] = np.eye(at["F"].stop - at["F"].start)
        # The feed-forward in force at step k: computed at s_a = R floor((k - D - d_c) / R).
        t_last = R * (k // R)
        j = (t_last - R * ((k - D - d_c) // R)) // R
        f = np.zeros((n, size))
        jb = j - 1 if p == 0 else j  # at p = 0, F was shifted during this step
        base = at["F"].start + n * jb
        f[:, base : base + n] = np.eye(n)
        y = np.zeros((3 * n, size))
        y[:, at["x"]] = Cy
        tau_d = -Kd @ y[:n] - Bd @ y[n : 2 * n] + f
        e = tau_d - y[2 * n :]
        I_row = np.zeros((n, size))
        I_row[:, at["I"]] = np.eye(n)
        I_new = I_row + dt * e
        u = tau_d + loop.torque_kp * e + loop.torque_ki_per_s * I_new
        A[at["I"]] = I_new if loop.torque_ki_per_s != 0 else 0.0
        A[at["x"], at["x"]] = Ap
        A[at["x"]] += Bp @ u
        mats.append(A)
    return mats
