"""Task coordinates of an arm: what they are, their Jacobian rows, and wrenches in task order.

A task coordinate is one of:

- ``x``, ``y``, ``z``: the end-effector site position in the world frame [m];
  Jacobian rows 0-2 of the world-aligned frame Jacobian; loaded by a force.
- ``rx``, ``ry``, ``rz``: the world-frame rotation vector of R R_ref^T [rad],
  the site's rotation away from a reference orientation R_ref (the robot's
  home orientation); Jacobian rows 3-5 (w_x, w_y, w_z), exact at R = R_ref and
  the linearization the gains are scheduled with everywhere; loaded by a torque.
- ``phi``: the rotation about the world y axis of a planar arm in the x-z plane
  [rad], atan2(R[0, 2], R[0, 0]); Jacobian row 4; loaded by a torque about y.
- ``q<i>``: joint i's angle [rad] (0-based), the coordinate added to make the
  Jacobian of a redundant arm square (paper, end of section 4); Jacobian row
  e_i; no end-effector wrench loads it.

``TaskSpace.error`` (Newton steps, eq. 41) takes rotations along the geodesic,
log(R_a R_b^T); ``difference`` subtracts component by component, which is the
geodesic to second order when both rotations are small from R_ref (the
experiments put R_ref at their own equilibrium for that reason).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np


def _pin() -> Any:
    """Pinocchio, for SO(3)'s exp and log (cheaper to import than scipy.spatial), imported on first use: a task's
    names are checked where no rotation is computed (`dic`'s parser builds every arm's), and pinocchio's import
    is a quarter of a process's start."""
    import pinocchio

    return pinocchio


# Index of each loadable task coordinate in a 6-D wrench [fx, fy, fz, tx, ty, tz],
# which is also its row in the world-aligned 6-D frame Jacobian [v; w].
WRENCH_INDEX = {"x": 0, "y": 1, "z": 2, "rx": 3, "ry": 4, "rz": 5, "phi": 4}
_JOINT = re.compile(r"q(\d+)$")


def joint_coordinate(name: str) -> int | None:
    """The joint index of a ``q<i>`` task coordinate, None for any other name."""
    m = _JOINT.match(name)
    return int(m.group(1)) if m else None


def validate_task(names: tuple[str, ...], n_joints: int) -> None:
    """Raise ValueError naming the problem if ``names`` is not a valid task for an n-joint arm."""
    if len(set(names)) != len(names):
        raise ValueError(f"task coordinates repeat: {names}")
    for name in names:
        i = joint_coordinate(name)
        if i is None and name not in WRENCH_INDEX:
            raise ValueError(f"unknown task coordinate {name!r}; valid: {', '.join(WRENCH_INDEX)}, q<i>")
        if i is not None and not 0 <= i < n_joints:
            raise ValueError(f"task coordinate {name!r}: joint index out of range 0..{n_joints - 1}")
    if "phi" in names and any(c in names for c in ("rx", "ry", "rz")):
        raise ValueError("phi and rx/ry/rz are two views of one rotation; use one")


def quat_to_matrix(quat_wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrix, shape (3, 3), of a unit quaternion [w, x, y, z]."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    return np.asarray(_pin().Quaternion(w, x, y, z).normalized().matrix())


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Rotation vector [rad], shape (3,), of a rotation matrix, shape (3, 3); |angle| <= pi."""
    return np.asarray(_pin().log3(np.asarray(R, dtype=float)))


def rotation_to_phi(R: np.ndarray) -> float:
    """Rotation about world y [rad] of a rotation matrix, shape (3, 3), that turns about y only."""
    return math.atan2(float(R[0, 2]), float(R[0, 0]))


def quat_to_phi(quat_wxyz: np.ndarray) -> float:
    """Rotation about world y [rad] of a pose whose rotation is about y only."""
    return rotation_to_phi(quat_to_matrix(quat_wxyz))


@dataclass(frozen=True)
class TaskSpace:
    """The task coordinates of one robot, in the order of its stiffness and damping lists.

    Attributes:
        names: Task coordinate names (see the module docstring), shape (m,).
        R_ref: Reference orientation of the rx/ry/rz coordinates, shape (3, 3).
    """

    names: tuple[str, ...]
    R_ref: np.ndarray = field(default_factory=lambda: np.eye(3))

    @property
    def m(self) -> int:
        return len(self.names)

    @property
    def loadable(self) -> tuple[int, ...]:
        """Indices of the coordinates an end-effector wrench loads (all but ``q<i>``)."""
        return tuple(i for i, c in enumerate(self.names) if c in WRENCH_INDEX)

    def jacobian(self, J6: np.ndarray) -> np.ndarray:
        """Task Jacobian, shape (m, n), from the world-aligned frame Jacobian [v; w], shape (6, n)."""
        J6 = np.asarray(J6, dtype=float)
        rows = []
        for c in self.names:
            i = joint_coordinate(c)
            if i is None:
                rows.append(J6[WRENCH_INDEX[c]])
            else:
                e = np.zeros(J6.shape[1])
                e[i] = 1.0
                rows.append(e)
        return np.array(rows)

    def values(self, pos: np.ndarray, R: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Task coordinates, shape (m,), of a site pose (position [m], rotation (3, 3)) at posture q [rad]."""
        rotvec = rotation_vector(np.asarray(R) @ self.R_ref.T) if any(c[0] == "r" for c in self.names) else None
        out = []
        for c in self.names:
            i = joint_coordinate(c)
            if i is not None:
                out.append(float(q[i]))
            elif c == "phi":
                out.append(rotation_to_phi(R))
            elif c[0] == "r":
                out.append(float(rotvec[WRENCH_INDEX[c] - 3]))  # type: ignore[index]
            else:
                out.append(float(pos[WRENCH_INDEX[c]]))
        return np.array(out)

    def values_from_quat(self, pos: np.ndarray, quat_wxyz: np.ndarray, q: np.ndarray) -> np.ndarray:
        """As ``values``, with the orientation as a unit quaternion [w, x, y, z]."""
        return self.values(pos, quat_to_matrix(quat_wxyz), q)

    def difference(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """a - b for two task-coordinate vectors, shape (m,), with angles wrapped to (-pi, pi]."""
        d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
        for i, c in enumerate(self.names):
            if c == "phi":
                d[i] = math.remainder(d[i], 2 * math.pi)
        return d

    def error(self, target: np.ndarray, pos: np.ndarray, R: np.ndarray, q: np.ndarray) -> np.ndarray:
        """target - values(pos, R, q), shape (m,), with the rotation part taken along the geodesic.

        With all of rx, ry, rz in the task the target is a full orientation
        R_t = exp(r_t) R_ref, and the rotation error is the world-frame rotation
        vector of R_t R^T: the quantity whose rate is the Jacobian's w rows, so a
        Newton step on it converges quadratically. Otherwise components are
        subtracted one by one (``difference``).
        """
        d = self.difference(target, self.values(pos, R, q))
        rot = [self.names.index(c) for c in ("rx", "ry", "rz") if c in self.names]
        if len(rot) == 3:
            R_t = _pin().exp3(np.asarray(target, dtype=float)[rot]) @ self.R_ref
            d[rot] = rotation_vector(R_t @ np.asarray(R).T)
        return d

    def to_wrench(self, values: np.ndarray) -> np.ndarray:
        """6-D wrench [fx, fy, fz, tx, ty, tz] [N, N m] with the task components set, others zero.

        Raises ValueError if a coordinate no wrench can load (``q<i>``) has a non-zero value.
        """
        w = np.zeros(6)
        for c, v in zip(self.names, np.asarray(values, dtype=float), strict=True):
            if c in WRENCH_INDEX:
                w[WRENCH_INDEX[c]] = v
            elif v != 0.0:
                raise ValueError(f"task coordinate {c!r} is a joint angle: no end-effector wrench loads it")
        return w

    def from_wrench(self, wrench: np.ndarray) -> np.ndarray:
        """Task components, shape (m,), of a 6-D wrench [N, N m]; 0 for ``q<i>`` coordinates."""
        return np.array([wrench[WRENCH_INDEX[c]] if c in WRENCH_INDEX else 0.0 for c in self.names])


def task_to_wrench(task: tuple[str, ...], values: np.ndarray) -> np.ndarray:
    """6-D wrench with the task components set (see TaskSpace.to_wrench)."""
    return TaskSpace(task).to_wrench(values)


def wrench_to_task(task: tuple[str, ...], wrench: np.ndarray) -> np.ndarray:
    """Task components of a 6-D wrench, shape (m,): [N] or [N m]."""
    return TaskSpace(task).from_wrench(wrench)
