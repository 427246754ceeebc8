"""Cartesian transfer functions of the joint-space impedance system (paper eqs. 24, 27-30).

Each joint is modelled, as in the paper's section 3, as a torque source on an
inertia: the joint-space system is A(s) theta = J^T F with
A(s) = D_theta s^2 + B_theta s + K_theta, where the decoupler supplies the
off-diagonal terms of B_theta and K_theta and, without it, only their
diagonals act. Then X/F(s) = J A(s)^-1 J^T (eqs. 27-29).
"""

from __future__ import annotations

import numpy as np


def parameter_count(n_joints: int) -> int:
    """Number p of joint-space impedance parameters to set for N joints (eq. 6).

    p = sum_{i=0}^{N-1} (-1)^i (N - i)^2, which equals N (N + 1) / 2, the
    independent entries of a symmetric N x N matrix.
    """
    if n_joints < 1:
        raise ValueError(f"n_joints must be >= 1, got {n_joints}")
    return sum((-1) ** i * (n_joints - i) ** 2 for i in range(n_joints))


def joint_system_matrix(
    s: complex, D_theta: np.ndarray, K_theta: np.ndarray, B_theta: np.ndarray, decoupler: bool
) -> np.ndarray:
    """A(s) = D_theta s^2 + B_theta s + K_theta, off-diagonal B, K dropped without the decoupler.

    Args:
        s: Laplace variable [1/s].
        D_theta: Joint inertia [kg m^2], shape (n, n) (the paper keeps only its diagonal).
        K_theta: Joint stiffness [N m/rad], shape (n, n).
        B_theta: Joint damping [N m s/rad], shape (n, n).
        decoupler: Whether the off-diagonal terms of K_theta and B_theta are applied.

    Returns:
        Complex matrix, shape (n, n).
    """
    if not decoupler:
        K_theta = np.diag(np.diag(K_theta))
        B_theta = np.diag(np.diag(B_theta))
    return D_theta * s**2 + B_theta * s + K_theta


def cartesian_compliance(
    s: complex, J: np.ndarray, D_theta: np.ndarray, K_theta: np.ndarray, B_theta: np.ndarray, decoupler: bool
) -> np.ndarray:
    """X/F(s) = J A(s)^-1 J^T, shape (m, m), [m/N] (eqs. 27-29)."""
    A = joint_system_matrix(s, D_theta, K_theta, B_theta, decoupler)
    return J @ np.linalg.solve(A, J.T)


def impedance_model_compliance(
    s: complex, J: np.ndarray, D_theta: np.ndarray, M_x: np.ndarray, B_x: np.ndarray, K_x: np.ndarray
) -> np.ndarray:
    """Eq. 24: x/F_d = ((D + M_x) s^2 + B_x s + K_x)^-1 with D = J^-T D_theta J^-1 (eq. 21).

    Args:
        J: Square task Jacobian, shape (n, n).
        D_theta: Joint inertia [kg m^2], shape (n, n).
        M_x: Desired (added) Cartesian inertia, shape (n, n); zeros for none.
        B_x, K_x: Cartesian damping and stiffness, shape (n, n).
    """
    J_inv = np.linalg.inv(J)
    D_x = J_inv.T @ D_theta @ J_inv
    return np.linalg.inv((D_x + M_x) * s**2 + B_x * s + K_x)
