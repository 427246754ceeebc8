"""Effective stiffness from static force/displacement samples (paper figs. 4-5)."""

from __future__ import annotations

import numpy as np


def fit_stiffness(displacements: np.ndarray, forces: np.ndarray, intercept: bool = False) -> np.ndarray:
    """Least-squares K such that F = K dx (+ c) for every sample.

    Args:
        displacements: Task displacements from the unloaded rest pose, shape (N, m).
        forces: Task forces (wrench components in task order) applied, shape (N, m).
        intercept: Also fit a constant force offset c, which absorbs an error in the
            measured rest pose (the slope K is then independent of it).

    Returns:
        K_eff, shape (m, m); not symmetrized, so any asymmetry stays visible.
    """
    D = np.asarray(displacements, dtype=float)
    F = np.asarray(forces, dtype=float)
    if D.shape != F.shape or D.ndim != 2:
        raise ValueError(f"displacements {D.shape} and forces {F.shape} must both be (N, m)")
    m = D.shape[1]
    need = m + 1 if intercept else m
    if D.shape[0] < need:
        raise ValueError(f"need at least {need} samples, got {D.shape[0]}")
    A = np.hstack([D, np.ones((D.shape[0], 1))]) if intercept else D
    K_t, *_ = np.linalg.lstsq(A, F, rcond=None)
    return K_t[:m].T


def relative_error(K_eff: np.ndarray, K_ref: np.ndarray) -> float:
    """||K_eff - K_ref||_F / ||K_ref||_F."""
    return float(np.linalg.norm(K_eff - K_ref) / np.linalg.norm(K_ref))


def scaled_compliance_error(K_eff: np.ndarray, K_ref: np.ndarray, K_scale: np.ndarray) -> float:
    """Relative compliance error with every coordinate in the units of its desired stiffness.

    ||W (K_eff^-1 - K_ref^-1) W|| / ||W K_ref^-1 W||, W = diag(K_scale)^1/2: the
    displacement per force, made dimensionless so that metres per newton and
    radians per newton metre count alike.

    Args:
        K_eff: Fitted stiffness, shape (m, m).
        K_ref: Predicted stiffness, shape (m, m).
        K_scale: Desired stiffness (its diagonal is used), shape (m, m).
    """
    W = np.diag(np.sqrt(np.diag(np.asarray(K_scale, dtype=float))))
    C_eff, C_ref = W @ np.linalg.inv(K_eff) @ W, W @ np.linalg.inv(K_ref) @ W
    return float(np.linalg.norm(C_eff - C_ref) / np.linalg.norm(C_ref))
