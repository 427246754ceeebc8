"""The linearized distributed loop's response to a joint torque step: the delay-margin model driven by an input.

The one-step maps of coupler/delay_margin.py (agent split) and coupler/drive_delay_margin.py (drive split)
carry the arm at rest at q0, its agents, drives, links and holds; both keep the plant state
x = (q, dq, a) first in their augmented state. An external joint torque tau (an end-effector force F
is tau = J^T F) acts on the links as the actuators' torque does, without passing the torque sensors:
over one control period, held, it adds E tau to x (E from the same discretization as the plant's),
so the loop with the step is z(k+1) = A_p z(k) + E tau on the x rows, p the step's phase in the
decoupler period. Everything is deviation from rest at q0.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from coupler.delay_margin import LinearArm, Loop, substep_matrices
from coupler.loop_stability import one_step_maps


def torque_input(arm: LinearArm, loop: Loop) -> np.ndarray:
    """E, shape (3n, n): the plant state's change over one control period from a joint torque [N m] held over it,
    discretized as ``coupler.delay_margin.plant_step`` discretizes the plant (MuJoCo's substeps, or exact)."""
    n, dt = arm.n, loop.dt
    if loop.physics_substeps > 0 and arm.actuator_lag_s > 0:
        A1, _, E1 = substep_matrices(arm, dt / loop.physics_substeps)
        E = np.zeros((3 * n, n))
        for _ in range(loop.physics_substeps):
            E = A1 @ E + E1
        return E
    Minv = np.linalg.inv(arm.M)
    Ac = np.zeros((3 * n, 3 * n))
    Ac[:n, n : 2 * n] = np.eye(n)
    Ac[n : 2 * n, :n] = -Minv @ arm.stiffness
    Ac[n : 2 * n, n : 2 * n] = -Minv @ arm.link_damping
    if arm.actuator_lag_s > 0:
        Ac[n : 2 * n, 2 * n :] = Minv
        Ac[2 * n :, 2 * n :] = -np.eye(n) / arm.actuator_lag_s
    Ec = np.zeros((3 * n, n))
    Ec[n : 2 * n] = Minv
    big = np.zeros((4 * n, 4 * n))
    big[: 3 * n, : 3 * n] = Ac * dt
    big[: 3 * n, 3 * n :] = Ec * dt
    return expm(big)[: 3 * n, 3 * n :]


def torque_step_response(
    arm: LinearArm, loop: Loop, torque: np.ndarray, steps: int, first_phase: int = 0
) -> np.ndarray:
    """Joint displacements q(k) [rad], shape (steps + 1, n), from rest, under ``torque`` [N m], shape (n,), held
    from step 0 on; step k is the loop's step of phase (first_phase + k) mod R (R = loop.decoupler_period)."""
    maps = one_step_maps(arm, loop)
    n, R = arm.n, loop.decoupler_period
    push = torque_input(arm, loop) @ np.asarray(torque, dtype=float)
    z = np.zeros(maps[0].shape[0])
    q = np.zeros((steps + 1, n))
    for k in range(steps):
        z = maps[(first_phase + k) % R] @ z
        z[: 3 * n] += push
        q[k + 1] = z[:n]
    return q
