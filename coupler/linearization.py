"""Stiffness error from the small-displacement linearization (paper section 4, eqs. 38-41)."""

from __future__ import annotations

import numpy as np


def linearization_error(J: np.ndarray, dtheta: np.ndarray, dx_true: np.ndarray) -> np.ndarray:
    """Eq. 38 per task coordinate: (J dtheta - dx_true) / dx_true.

    Args:
        J: Task Jacobian at the equilibrium, shape (m, n).
        dtheta: Joint displacement theta - theta_d [rad], shape (n,).
        dx_true: Task displacement Lambda(theta) - Lambda(theta_d), shape (m,), non-zero.
    """
    dx_true = np.asarray(dx_true, dtype=float)
    if np.any(dx_true == 0):
        raise ValueError("eq. 38 needs every component of the true displacement to be non-zero")
    return (J @ dtheta - dx_true) / dx_true


def effective_stiffness(K_desired: np.ndarray, J: np.ndarray, dtheta: np.ndarray, dx_true: np.ndarray) -> np.ndarray:
    """Eq. 39 per task coordinate: K_desired * (J dtheta) / dx_true, shape (m,)."""
    return np.asarray(K_desired, dtype=float) * (1.0 + linearization_error(J, dtheta, dx_true))


def incremental_equilibrium(theta: np.ndarray, J: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """Eq. 41: theta_d,new = theta + J^-1 dx, J the task Jacobian at theta, shape (m, n).

    For m < n (a redundant arm holding its self-motion in the nullspace) J^-1 is
    the pseudo-inverse: the smallest joint step that makes the task move dx.
    """
    J = np.asarray(J, dtype=float)
    if J.shape[0] == J.shape[1]:
        return np.asarray(theta, dtype=float) + np.linalg.solve(J, dx)
    return np.asarray(theta, dtype=float) + np.linalg.pinv(J) @ np.asarray(dx, dtype=float)
