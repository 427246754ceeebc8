"""Step response of the Cartesian impedance model of eq. 24, exactly discretized."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm


def model_step_response(
    M: np.ndarray, B: np.ndarray, K: np.ndarray, force: np.ndarray, times: np.ndarray
) -> np.ndarray:
    """x(t) of M x'' + B x' + K x = F 1(t), starting at rest at x = 0.

    Eq. 24 with M = D + M_x (D the arm's task-space inertia, eq. 21), B = B_x,
    K = K_x. Computed with the matrix exponential of the state-space system,
    so it is exact at every requested time; at evenly spaced times (a run's samples) one exponential of
    the spacing is applied from sample to sample (a few ulps from the exact value per step).

    Args:
        M: Task-space inertia, shape (m, m).
        B: Task-space damping, shape (m, m).
        K: Task-space stiffness, shape (m, m).
        force: Step force in task coordinates, shape (m,).
        times: Times after the step [s], shape (N,), >= 0.

    Returns:
        Displacements, shape (N, m).
    """
    m = M.shape[0]
    M_inv = np.linalg.inv(M)
    A = np.block([[np.zeros((m, m)), np.eye(m)], [-M_inv @ K, -M_inv @ B]])
    # Augment with the constant input so that one exponential gives the forced response.
    b = np.concatenate([np.zeros(m), M_inv @ force])
    A_aug = np.zeros((2 * m + 1, 2 * m + 1))
    A_aug[: 2 * m, : 2 * m] = A
    A_aug[: 2 * m, 2 * m] = b
    z0 = np.zeros(2 * m + 1)
    z0[-1] = 1.0
    t = np.asarray(times, dtype=float)
    steps = np.diff(t)
    if len(t) > 2 and steps[0] > 0 and np.all(np.abs(steps - steps[0]) <= 1e-9 * steps[0]):
        phi = expm(A_aug * steps[0])
        z = expm(A_aug * t[0]) @ z0
        out = np.empty((len(t), m))
        for i in range(len(t)):
            out[i] = z[:m]
            z = phi @ z
        return out
    return np.array([(expm(A_aug * ti) @ z0)[:m] for ti in t])
