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
        J: Task Jacobian of the loaded coordinates, shape (m, n), m <= n, full row rank.
        K_theta: Joint stiffness whose diagonal the PD loops apply, shape (n, n).

    Returns:
        (J diag(K_theta)^-1 J^T)^-1, shape (m, m): J^-T diag(K_theta) J^-1 for a
        square J, the prediction for a PD-only arm.
    """
    return tip_stiffness(J, np.diag(np.diag(np.asarray(K_theta, dtype=float))))


def tip_stiffness(J: np.ndarray, K_theta: np.ndarray) -> np.ndarray:
    """Static stiffness a tip wrench sees on the task coordinates of J when the joints apply K_theta.

    A wrench F loads the joints with J^T F; they yield K_theta^-1 J^T F and the
    tip moves J K_theta^-1 J^T F.

    Args:
        J: Task Jacobian of the loaded coordinates, shape (m, n), m <= n, full row rank.
        K_theta: Joint stiffness, positive definite, shape (n, n), [N m/rad].

    Returns:
        (J K_theta^-1 J^T)^-1, shape (m, m): K_x for K_theta = J^T K_x J with J
        square, and for the nullspace impedance of coupler.redundancy.
    """
    J = np.asarray(J, dtype=float)
    return np.linalg.inv(J @ np.linalg.solve(np.asarray(K_theta, dtype=float), J.T))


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
