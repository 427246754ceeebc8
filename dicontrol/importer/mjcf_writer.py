"""Write a compiled MuJoCo model back as MJCF text, every number at full precision.

MuJoCo's own writer (``MjSpec.to_xml``) prints six significant digits, which moves inertias and link
offsets by up to 5e-7 relative: enough to make the two engines disagree with the source at that level.
This writer prints what the compiler computed (each body's pose in its parent, its inertia in its
principal frame, each joint's axis and anchor) with Python's shortest round-trip ``repr`` and keeps only
what dic uses: bodies, hinge joints, primitive geoms (for pictures; no contact), sites, and one lagged
torque actuator per joint given.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np

# Geom types a picture can draw without a file; meshes, height fields and SDFs are not written.
PRIMITIVES = {
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
}
JOINT_TYPES = {int(mujoco.mjtJoint.mjJNT_HINGE): "hinge", int(mujoco.mjtJoint.mjJNT_SLIDE): "slide"}
_SIZES = {"sphere": 1, "capsule": 2, "ellipsoid": 3, "cylinder": 2, "box": 3}


@dataclass(frozen=True)
class Actuator:
    """One lagged torque actuator: its joint, torque limit [N m] > 0 and time constant [s] > 0."""

    joint: str
    limit: float
    lag_s: float


@dataclass(frozen=True)
class JointDynamics:
    """A joint's rotor inertia [kg m^2], viscous damping [N m s/rad] and Coulomb friction [N m]."""

    armature: float
    damping: float
    frictionloss: float


def _num(values: Sequence[float] | np.ndarray | float) -> str:
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    return " ".join(repr(float(v) + 0.0) for v in arr)  # + 0.0: no "-0.0"


def _attrs(**kw: str) -> str:
    return "".join(f" {k}={quoteattr(v)}" for k, v in kw.items())


def write_mjcf(
    model: mujoco.MjModel,
    name: str,
    dynamics: dict[str, JointDynamics],
    actuators: Sequence[Actuator],
    extra_sites: dict[str, tuple[str, np.ndarray, np.ndarray]] | None = None,
    bones: bool = True,
    comment: str = "",
) -> str:
    """MJCF text of ``model``'s kinematic tree with the given joint dynamics and actuators.

    Joints keep their type (a locked gripper's slides stay slides); the caller checks that the joints it
    gives actuators are hinges.

    Args:
        model: A compiled model whose joints are all hinges with zero reference angle.
        name: The model's name.
        dynamics: Per joint name, the values to write (every joint of the model).
        actuators: The actuators, in the order they are to have.
        extra_sites: Sites to add: site name -> (body name, position [m] in the body, shape (3,), orientation
            in the body as a quaternion [w, x, y, z], shape (4,)).
        bones: Also draw a thin capsule from each body to each child body (pictures of arms whose
            geometry was meshes).
        comment: An XML comment put at the top (where the file came from).
    """
    extra_sites = extra_sites or {}
    children: dict[int, list[int]] = {}
    for b in range(1, model.nbody):
        children.setdefault(int(model.body_parentid[b]), []).append(b)
    lines: list[str] = []
    if comment:
        lines.append("<!-- " + comment.replace("--", "- -") + " -->")
    g = model.opt.gravity
    lines += [
        f"<mujoco{_attrs(model=name)}>",
        '  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>',
        f'  <option timestep="0.0005"{_attrs(gravity=_num(g))} integrator="implicitfast"/>',
        "  <default>",
        '    <geom contype="0" conaffinity="0" group="1"/>',
        "  </default>",
        "  <worldbody>",
    ]

    def geoms_and_sites(b: int, pad: str) -> None:
        for gi in np.flatnonzero(model.geom_bodyid == b):
            kind = PRIMITIVES.get(int(model.geom_type[gi]))
            if kind is None:
                continue
            lines.append(
                f"{pad}<geom{_attrs(type=kind, size=_num(model.geom_size[gi][: _SIZES[kind]]))}"
                f"{_attrs(pos=_num(model.geom_pos[gi]), quat=_num(model.geom_quat[gi]))}/>"
            )
        if bones:
            for c in children.get(b, []):
                tip = model.body_pos[c]
                if b and np.linalg.norm(tip) > 1e-6:
                    lines.append(f"{pad}<geom{_attrs(type='capsule', size='0.01', fromto=_num([0, 0, 0, *tip]))}/>")
        for si in np.flatnonzero(model.site_bodyid == b):
            lines.append(
                f"{pad}<site{_attrs(name=model.site(int(si)).name, pos=_num(model.site_pos[si]))}"
                f"{_attrs(quat=_num(model.site_quat[si]))}/>"
            )
        body_name = model.body(b).name
        for site, (on, pos, quat) in extra_sites.items():
            if on == body_name:
                lines.append(f"{pad}<site{_attrs(name=site, pos=_num(pos), quat=_num(quat))}/>")

    def body(b: int, depth: int) -> None:
        pad = "  " * (depth + 2)
        lines.append(
            f"{pad}<body{_attrs(name=model.body(b).name, pos=_num(model.body_pos[b]))}"
            f"{_attrs(quat=_num(model.body_quat[b]))}>"
        )
        inner = pad + "  "
        lines.append(
            f"{inner}<inertial{_attrs(pos=_num(model.body_ipos[b]), quat=_num(model.body_iquat[b]))}"
            f"{_attrs(mass=_num(model.body_mass[b]), diaginertia=_num(model.body_inertia[b]))}/>"
        )
        for j in range(int(model.body_jntadr[b]), int(model.body_jntadr[b]) + int(model.body_jntnum[b])):
            jname = model.joint(j).name
            d = dynamics[jname]
            kind = JOINT_TYPES[int(model.jnt_type[j])]
            attrs = {"name": jname, "type": kind, "pos": _num(model.jnt_pos[j]), "axis": _num(model.jnt_axis[j])}
            if model.jnt_limited[j]:
                attrs["range"] = _num(model.jnt_range[j])
            attrs.update(armature=_num(d.armature), damping=_num(d.damping), frictionloss=_num(d.frictionloss))
            lines.append(f"{inner}<joint{_attrs(**attrs)}/>")
        geoms_and_sites(b, inner)
        for c in children.get(b, []):
            body(c, depth + 1)
        lines.append(f"{pad}</body>")

    geoms_and_sites(0, "    ")
    for c in children.get(0, []):
        body(c, 0)
    lines += ["  </worldbody>", "  <actuator>"]
    for a in actuators:
        lines.append(
            f'    <general{_attrs(name=a.joint + "_torque", joint=a.joint)} dyntype="filter"'
            f'{_attrs(dynprm=_num(a.lag_s))} gainprm="1" biasprm="0 0 0"'
            f"{_attrs(forcerange=_num([-a.limit, a.limit]))}/>"
        )
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)
