"""The whole arm for a 3-D view, from its MuJoCo model: each body's transform from its parent at a joint
state, each geom as a primitive in its body's frame, the end effector's site frame, the equilibrium pose,
and the wrench as an arrow. Numbers only (no Foxglove types, no I/O): the recorder turns them into
messages.

Frames are named after the model's bodies (``body<i>`` for an unnamed one), under ``world``; the end
effector's frame is ``ee``, a child of its body; the equilibrium is ``equilibrium``, a child of ``world``.
Positions in m, quaternions [w, x, y, z].
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike

WORLD, EE, EQUILIBRIUM = "world", "ee", "equilibrium"
ARROW_M_PER_N = 0.01  # [m/N]: the wrench arrow's length per newton of force
ARROW_MAX_M = 0.5  # [m]: and at most this long


@dataclass(frozen=True)
class Transform:
    """``child``'s pose in ``parent``'s frame: translation [m], shape (3,); rotation [w, x, y, z], shape (4,)."""

    parent: str
    child: str
    translation: tuple[float, float, float]
    rotation: tuple[float, float, float, float]


@dataclass(frozen=True)
class Primitive:
    """One geom as a drawable primitive in its body's frame.

    Attributes:
        kind: ``"cube"``, ``"sphere"`` or ``"cylinder"`` (a capsule is a cylinder and two spheres).
        position: Its centre in the body's frame [m], shape (3,).
        rotation: Its orientation in the body's frame [w, x, y, z], shape (4,); a cylinder's axis is its z.
        size: Its bounding box [m], shape (3,).
        rgba: Its colour, shape (4,), each in [0, 1].
    """

    kind: str
    position: tuple[float, float, float]
    rotation: tuple[float, float, float, float]
    size: tuple[float, float, float]
    rgba: tuple[float, float, float, float]


def _t3(v: np.ndarray) -> tuple[float, float, float]:
    return float(v[0]), float(v[1]), float(v[2])


def _t4(v: np.ndarray) -> tuple[float, float, float, float]:
    return float(v[0]), float(v[1]), float(v[2]), float(v[3])


class ArmScene:
    """The frames and the geometry of one model (``load_mujoco_model``'s, locked joints removed); ``names``
    are its frames (bodies), ``joint_names`` its joints in order."""

    def __init__(self, model: mujoco.MjModel, ee_site: str) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.names = [WORLD] + [model.body(b).name or f"body{b}" for b in range(1, model.nbody)]
        self.joint_names = [model.joint(j).name or f"joint{j}" for j in range(model.njnt)]
        self.site = model.site(ee_site).id
        self.site_body = int(model.site_bodyid[self.site])

    def _at(self, q: ArrayLike) -> None:
        self.data.qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)

    def transforms(self, q: ArrayLike) -> list[Transform]:
        """Every body's transform from its parent at joint angles q [rad], shape (n,), and the ee site's."""
        self._at(q)
        d, out = self.data, []
        inv, rel = np.zeros(4), np.zeros(4)
        for b in range(1, self.model.nbody):
            p = int(self.model.body_parentid[b])
            R_p = d.xmat[p].reshape(3, 3)
            mujoco.mju_negQuat(inv, d.xquat[p])
            mujoco.mju_mulQuat(rel, inv, d.xquat[b])
            out.append(Transform(self.names[p], self.names[b], _t3(R_p.T @ (d.xpos[b] - d.xpos[p])), _t4(rel)))
        out.append(
            Transform(
                self.names[self.site_body],
                EE,
                _t3(self.model.site_pos[self.site]),
                _t4(self.model.site_quat[self.site]),
            )
        )
        return out

    def ee_pose(self, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The end effector's position [m], shape (3,), and orientation [w, x, y, z], shape (4,), in the world
        frame at joint angles q [rad]."""
        self._at(q)
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self.site])
        return self.data.site_xpos[self.site].copy(), quat

    def equilibrium(self, q_d: ArrayLike) -> Transform:
        """The equilibrium pose: the end effector's pose at the equilibrium posture q_d [rad], shape (n,)."""
        pos, quat = self.ee_pose(q_d)
        return Transform(WORLD, EQUILIBRIUM, _t3(pos), _t4(quat))

    def primitives(self) -> dict[str, list[Primitive]]:
        """Each body's geoms as primitives in its frame, by frame name (bodies without geoms left out)."""
        m = self.model
        out: dict[str, list[Primitive]] = {}
        G = mujoco.mjtGeom
        for g in range(m.ngeom):
            kind, size = int(m.geom_type[g]), m.geom_size[g]
            pos, quat, rgba = m.geom_pos[g], m.geom_quat[g], _t4(m.geom_rgba[g])
            shapes: list[Primitive] = []
            if kind == int(G.mjGEOM_BOX):
                shapes.append(Primitive("cube", _t3(pos), _t4(quat), _t3(2 * size), rgba))
            elif kind == int(G.mjGEOM_SPHERE):
                shapes.append(Primitive("sphere", _t3(pos), _t4(quat), _t3(np.full(3, 2 * size[0])), rgba))
            elif kind == int(G.mjGEOM_ELLIPSOID):
                shapes.append(Primitive("sphere", _t3(pos), _t4(quat), _t3(2 * size), rgba))
            elif kind in (int(G.mjGEOM_CYLINDER), int(G.mjGEOM_CAPSULE)):
                r, h = float(size[0]), float(size[1])
                shapes.append(Primitive("cylinder", _t3(pos), _t4(quat), (2 * r, 2 * r, 2 * h), rgba))
                if kind == int(G.mjGEOM_CAPSULE):
                    axis = np.zeros(3)
                    mujoco.mju_rotVecQuat(axis, np.array([0.0, 0.0, h]), quat)
                    for end in (pos + axis, pos - axis):
                        shapes.append(Primitive("sphere", _t3(end), _t4(quat), (2 * r, 2 * r, 2 * r), rgba))
            if shapes:
                out.setdefault(self.names[int(m.geom_bodyid[g])], []).extend(shapes)
        return out


def wrench_arrow(force: ArrayLike) -> tuple[tuple[float, float, float, float], float] | None:
    """The orientation [w, x, y, z] turning +x onto the force [N], shape (3,), and the arrow's length [m]
    (ARROW_M_PER_N, at most ARROW_MAX_M); None for no force."""
    f = np.asarray(force, dtype=float)
    norm = float(np.linalg.norm(f))
    if norm == 0.0:
        return None
    quat = np.zeros(4)
    x = np.array([1.0, 0.0, 0.0])
    u = f / norm
    axis = np.cross(x, u)
    s, c = float(np.linalg.norm(axis)), float(x @ u)
    if s < 1e-12:
        quat[:] = (1.0, 0.0, 0.0, 0.0) if c > 0 else (0.0, 0.0, 0.0, 1.0)  # along +x, or turned about z
    else:
        mujoco.mju_axisAngle2Quat(quat, axis / s, float(np.arctan2(s, c)))
    return _t4(quat), min(ARROW_MAX_M, ARROW_M_PER_N * norm)
