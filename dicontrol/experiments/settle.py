"""When has the arm come to rest? A pure test on a window of task poses."""

from __future__ import annotations

import numpy as np


def is_settled(
    times: np.ndarray, poses: np.ndarray, reference: np.ndarray, scale: float, window_s: float, rel_tol: float
) -> bool:
    """True when the pose moved less than ``rel_tol`` of its displacement over the last ``window_s``.

    Args:
        times: Simulation times [s], shape (N,), increasing.
        poses: Task poses at those times, shape (N, m).
        reference: Pose the displacement is measured from, shape (m,).
        scale: Floor of the displacement magnitude (same units as poses).
        window_s: Length of the window looked at [s].
        rel_tol: Allowed motion over the window relative to the displacement [-].
    """
    if len(times) < 2 or times[-1] - times[0] < window_s:
        return False
    start = int(np.searchsorted(times, times[-1] - window_s))
    motion = float(np.max(np.linalg.norm(poses[start:] - poses[-1], axis=1)))
    displacement = max(float(np.linalg.norm(poses[-1] - reference)), scale)
    return motion < rel_tol * displacement
