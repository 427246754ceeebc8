"""Redundancy (section 2): how coupled a joint impedance is, and holding the self-motion.

A redundant arm (n joints, m < n controlled task coordinates) leaves an
(n - m)-dimensional self-motion that the task impedance J^T Z_c J does not
hold. Two ways to hold it:

- ``augmented`` (the paper, end of section 4): add task coordinates until J is
  square, here a joint angle q<i>, with its own stiffness and damping;
- ``nullspace``: Z_theta = J^T Z_c J + N^T Z_n N with N = I - J^+ J the
  projector on the self-motion (J^+ the Moore-Penrose pseudo-inverse) and
  Z_n = b_n s + k_n a scalar joint impedance. Because N J^+ = 0, a tip wrench
  still sees exactly Z_c (coupler.impedance.tip_stiffness); only the
  self-motion is held, and the joint impedance's diagonal, which is all the PD
  loops apply without the decoupler, is different.
"""

from __future__ import annotations

import numpy as np


def coupling_index(Z_theta: np.ndarray) -> float:
    """Normalized off-diagonal size of a joint impedance: ||offdiag(Z)||_F / ||Z||_F, in [0, 1).

    0 means a diagonal Z_theta: PD loops alone give the programmed Cartesian
    impedance, and the decoupler has nothing to add.
    """
    Z = np.asarray(Z_theta, dtype=float)
    off = Z - np.diag(np.diag(Z))
    return float(np.linalg.norm(off) / np.linalg.norm(Z))


def nullspace_projector(J: np.ndarray) -> np.ndarray:
    """N = I - J^+ J, shape (n, n), for a task Jacobian J, shape (m, n), of full row rank m < n.

    Symmetric and idempotent: N^T N = N.
    """
    J = np.asarray(J, dtype=float)
    return np.eye(J.shape[1]) - np.linalg.pinv(J) @ J


def nullspace_impedance(
    J: np.ndarray, K_x: np.ndarray, B_x: np.ndarray, k_null: float, b_null: float
) -> tuple[np.ndarray, np.ndarray]:
    """Joint stiffness and damping holding the task by Z_c and the self-motion by a nullspace term.

    Args:
        J: Task Jacobian of the controlled coordinates, shape (m, n), m < n, full row rank.
        K_x: Task stiffness, symmetric, shape (m, m), [N/m] or [N m/rad].
        B_x: Task damping, symmetric, shape (m, m), [N s/m] or [N m s/rad].
        k_null: Self-motion stiffness [N m/rad], > 0.
        b_null: Self-motion damping [N m s/rad], > 0.

    Returns:
        (K_theta, B_theta), each symmetric positive definite, shape (n, n):
        J^T K_x J + k_null N and J^T B_x J + b_null N.
    """
    J = np.asarray(J, dtype=float)
    N = nullspace_projector(J)
    return J.T @ np.asarray(K_x) @ J + k_null * N, J.T @ np.asarray(B_x) @ J + b_null * N
