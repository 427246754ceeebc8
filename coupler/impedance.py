"""Mapping a Cartesian impedance to joint space and back (paper eqs. 5, 18-21)."""

from __future__ import annotations

import numpy as np


def joint_impedance(J: np.ndarray, K_x: np.ndarray, B_x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint-space stiffness and damping of a Cartesian impedance, Z_theta = J^T Z_c J (eq. 5).

    Args:
        J: Task Jacobian at the scheduling posture, shape (m, n).
        K_x: Cartesian stiffness, symmetric, shape (m, m), [N/m] or [N m/rad].
        B_x: Cartesian damping, symmetric, shape (m, m), [N s/m] or [N m s/rad].

    Returns:
        (K_theta [N m/rad], B_theta [N m s/rad]), each symmetric, shape (n, n).
        Row i is what agent i applies: the diagonal in its PD loop, the rest in
        its decoupler (eq. 8).
    """
    J = np.asarray(J, dtype=float)
    return J.T @ np.asarray(K_x) @ J, J.T @ np.asarray(B_x) @ J


def pd_only_cartesian_stiffness(J: np.ndarray, K_theta: np.ndarray) -> np.ndarray:
    """Cartesian stiffness seen at the tip when only diag(K_theta) is applied (no decoupler).

    Args:
        J: Square task Jacobian, shape (n, n).
        K_theta: Joint stiffness whose diagonal the PD loops apply, shape (n, n).

    Returns:
        J^-T diag(K_theta) J^-1, shape (n, n), the prediction for a PD-only arm.
    """
    J_inv = np.linalg.inv(J)
    return J_inv.T @ np.diag(np.diag(K_theta)) @ J_inv


def cartesian_inertia(J: np.ndarray, D_theta: np.ndarray) -> np.ndarray:
    """Arm inertia seen in task space, (J D_theta^-1 J^T)^-1 (eq. 21 when J is square).

    Args:
        J: Task Jacobian, shape (m, n), m <= n, full row rank.
        D_theta: Joint-space inertia [kg m^2], shape (n, n).

    Returns:
        Task-space inertia, shape (m, m), [kg] or [kg m^2].
    """
    return np.linalg.inv(J @ np.linalg.solve(D_theta, J.T))


def critical_damping(stiffness: np.ndarray, inertia: np.ndarray, ratio: float = 1.0) -> np.ndarray:
    """Diagonal damping giving each task axis the damping ``ratio`` for its own inertia.

    Args:
        stiffness: Diagonal task stiffness, shape (m,).
        inertia: Task-space inertia, shape (m, m); its diagonal is used.
        ratio: Damping ratio zeta [-]; 1 is critical.

    Returns:
        b_i = 2 zeta sqrt(k_i Lambda_ii), shape (m,).
    """
    return 2.0 * ratio * np.sqrt(np.asarray(stiffness) * np.diag(inertia))


def loaded_stiffness(K: np.ndarray, loaded: tuple[int, ...]) -> np.ndarray:
    """Stiffness seen on the coordinates ``loaded`` when the other coordinates carry no force.

    With F nonzero only on ``loaded``, dx = K^-1 F, so the loaded block relates
    F_L = ((K^-1)_LL)^-1 dx_L, the Schur complement of the unloaded block.  It
    is K_LL itself when K is block diagonal (e.g. a diagonal K_x), which is how
    an end-effector wrench measures the pose stiffness of an arm whose extra
    task coordinate is a joint angle.

    Args:
        K: Task stiffness, symmetric positive definite, shape (m, m).
        loaded: Indices of the loaded coordinates, length l <= m.

    Returns:
        Stiffness on the loaded coordinates, shape (l, l), same units as K.
    """
    idx = np.asarray(loaded, dtype=int)
    C = np.linalg.inv(np.asarray(K, dtype=float))
    return np.linalg.inv(C[np.ix_(idx, idx)])
