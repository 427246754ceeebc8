"""Effective stiffness from static force/displacement samples (paper figs. 4-5)."""

from __future__ import annotations

import numpy as np


def fit_stiffness(displacements: np.ndarray, forces: np.ndarray) -> np.ndarray:
    """Least-squares K such that F = K dx for every sample (no intercept).

    Args:
        displacements: Task displacements from the unloaded rest pose, shape (N, m).
        forces: Task forces (wrench components in task order) applied, shape (N, m).

    Returns:
        K_eff, shape (m, m); not symmetrized, so any asymmetry stays visible.
    """
    D = np.asarray(displacements, dtype=float)
    F = np.asarray(forces, dtype=float)
    if D.shape != F.shape or D.ndim != 2:
        raise ValueError(f"displacements {D.shape} and forces {F.shape} must both be (N, m)")
    if D.shape[0] < D.shape[1]:
        raise ValueError(f"need at least {D.shape[1]} samples, got {D.shape[0]}")
    K_t, *_ = np.linalg.lstsq(D, F, rcond=None)
    return K_t.T


def relative_error(K_eff: np.ndarray, K_ref: np.ndarray) -> float:
    """||K_eff - K_ref||_F / ||K_ref||_F."""
    return float(np.linalg.norm(K_eff - K_ref) / np.linalg.norm(K_ref))
