"""Task coordinates from a world-frame pose, and wrenches in task order.

Task coordinates: ``x``, ``y``, ``z`` are the site position [m]; ``phi`` is the
site's rotation about the world y axis [rad] (the end-effector angle of a
planar arm in the x-z plane), whose rate is row 4 (w_y) of the frame Jacobian.
"""

from __future__ import annotations

import math

import numpy as np

# Index of each task coordinate in a 6-D wrench [fx, fy, fz, tx, ty, tz].
WRENCH_INDEX = {"x": 0, "y": 1, "z": 2, "phi": 4}


def quat_to_phi(quat_wxyz: np.ndarray) -> float:
    """Rotation about world y [rad] of a pose whose rotation is about y only."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    r02 = 2.0 * (x * z + w * y)
    r00 = 1.0 - 2.0 * (y * y + z * z)
    return math.atan2(r02, r00)


def rotation_to_phi(R: np.ndarray) -> float:
    """Rotation about world y [rad] of a rotation matrix, shape (3, 3), that turns about y only."""
    return math.atan2(float(R[0, 2]), float(R[0, 0]))


def task_from_pose_matrix(task: tuple[str, ...], pos: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Task coordinates from a position [m] and rotation matrix, shape (m,)."""
    return np.array([rotation_to_phi(R) if name == "phi" else float(pos["xyz".index(name)]) for name in task])


def pose_to_task(task: tuple[str, ...], pos: np.ndarray, quat_wxyz: np.ndarray) -> np.ndarray:
    """Task coordinates of a pose, shape (m,): [m] for x/y/z, [rad] for phi."""
    out = []
    for name in task:
        out.append(quat_to_phi(quat_wxyz) if name == "phi" else float(pos["xyz".index(name)]))
    return np.array(out)


def task_to_wrench(task: tuple[str, ...], values: np.ndarray) -> np.ndarray:
    """6-D wrench [fx, fy, fz, tx, ty, tz] with the task components set, others zero."""
    w = np.zeros(6)
    for name, v in zip(task, values, strict=False):
        w[WRENCH_INDEX[name]] = v
    return w


def wrench_to_task(task: tuple[str, ...], wrench: np.ndarray) -> np.ndarray:
    """Task components of a 6-D wrench, shape (m,): [N] or [N m]."""
    return np.array([wrench[WRENCH_INDEX[name]] for name in task], dtype=float)
