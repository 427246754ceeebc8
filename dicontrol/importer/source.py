"""Read a URDF or MJCF arm into a compiled MuJoCo model and what it says about each joint's limits.

A URDF's meshes (often ``package://`` paths and DAE visuals MuJoCo cannot open) are not needed: dic
takes the dynamics from the ``<inertial>`` elements, so every ``<visual>`` and every mesh
``<collision>`` is dropped before MuJoCo reads it, and fixed links are kept as bodies
(``fusestatic="false"``) so that a tool flange can be the end effector. An MJCF file is read as it is;
if its mesh files cannot be opened, its meshes are dropped and its bodies' explicit inertials kept.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from dicontrol.common.errors import ModelError
from dicontrol.model.mujoco_model import LAGGED


@dataclass
class Source:
    """An arm as read from its file.

    Attributes:
        path: The source file.
        kind: ``"urdf"`` or ``"mjcf"``.
        model: The compiled MuJoCo model of the whole source (every joint).
        effort: Per joint name, the torque limit [N m] the source gives (URDF ``effort``, MJCF
            ``forcerange``, a plain motor's ``ctrlrange``, ``actuatorfrcrange``; the tightest), where it gives one.
        velocity: Per joint name, the velocity limit [rad/s] the source gives (URDF only).
        actuators: Per joint name, what the source's actuator was, for the replacements said aloud.
        notes: What the reading dropped or changed, one sentence each.
    """

    path: Path
    kind: str
    model: mujoco.MjModel
    effort: dict[str, float] = field(default_factory=dict)
    velocity: dict[str, float] = field(default_factory=dict)
    actuators: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _urdf_text(path: Path, notes: list[str], lock: tuple[str, ...]) -> str:
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"cannot read the URDF {path}: {exc}") from None
    if root.tag != "robot":
        raise ModelError(f"{path}: the root element is <{root.tag}>, a URDF's is <robot>")
    dropped = 0
    for link in root.iter("link"):
        for el in link.findall("visual"):
            link.remove(el)
            dropped += 1
        for el in link.findall("collision"):
            if el.find("geometry/mesh") is not None:
                link.remove(el)
                dropped += 1
    for tag in ("gazebo", "transmission", "mujoco"):
        for el in root.findall(tag):
            root.remove(el)
    for joint in root.iter("joint"):
        if joint.get("type") in ("floating", "planar"):
            raise ModelError(
                f"{path}: joint {joint.get('name')!r} is {joint.get('type')}: dic controls fixed-base "
                f"arms of one-angle joints"
            )
        mimic = joint.find("mimic")
        if mimic is not None and joint.get("name") in lock:
            joint.remove(mimic)  # held at 0 like the joint it follows
        elif mimic is not None:
            raise ModelError(
                f"{path}: joint {joint.get('name')!r} mimics another (<mimic>): dic drives every "
                f"joint on its own; lock it with --lock {joint.get('name')}"
            )
    if dropped:
        notes.append(f"dropped {dropped} visual and mesh collision elements (dic needs the inertials only)")
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(
        mj,
        "compiler",
        {"fusestatic": "false", "discardvisual": "true", "inertiafromgeom": "false", "strippath": "false"},
    )
    return ET.tostring(root, encoding="unicode")


def _urdf_limits(path: Path) -> tuple[dict[str, float], dict[str, float]]:
    """Each joint's effort [N m] and velocity [rad/s] limits as Pinocchio reads the URDF."""
    import pinocchio as pin

    try:
        pm = pin.buildModelFromUrdf(str(path))
    except (ValueError, RuntimeError) as exc:
        raise ModelError(f"Pinocchio cannot read the URDF {path}: {exc}") from None
    effort, velocity = {}, {}
    for j in range(1, pm.njoints):
        name, iv = pm.names[j], pm.joints[j].idx_v
        if pm.joints[j].nv != 1:
            continue
        if np.isfinite(pm.effortLimit[iv]) and pm.effortLimit[iv] > 0:
            effort[name] = float(pm.effortLimit[iv])
        if np.isfinite(pm.velocityLimit[iv]) and pm.velocityLimit[iv] > 0:
            velocity[name] = float(pm.velocityLimit[iv])
    return effort, velocity


def _compile_mjcf(path: Path, notes: list[str]) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except (ValueError, RuntimeError, OSError) as first:
        try:
            spec = mujoco.MjSpec.from_file(str(path))
        except (ValueError, RuntimeError, OSError):
            raise ModelError(f"MuJoCo cannot read {path}: {first}") from None
        meshes = [g for g in spec.geoms if g.type == mujoco.mjtGeom.mjGEOM_MESH]
        if not meshes:
            raise ModelError(f"MuJoCo cannot read {path}: {first}") from None
        implicit = [
            b.name or "(unnamed)"
            for b in spec.bodies[1:]
            if not b.explicitinertial and any(g.type == mujoco.mjtGeom.mjGEOM_MESH for g in b.geoms)
        ]
        if implicit:
            raise ModelError(
                f"MuJoCo cannot read {path} ({str(first).splitlines()[0][:120]}), and without its "
                f"meshes the bodies {implicit} would lose the mass their meshes give them (no "
                f"<inertial>): make the mesh files readable"
            ) from None
        for g in meshes:
            spec.delete(g)
        for m in list(spec.meshes):
            spec.delete(m)
        try:
            model = spec.compile()
        except (ValueError, RuntimeError) as exc:
            raise ModelError(f"MuJoCo cannot compile {path}, even without its meshes: {first}; then {exc}") from None
        notes.append(
            f"its mesh files could not be read ({str(first).splitlines()[0][:120]}): dropped "
            f"{len(meshes)} mesh geoms, kept the bodies' explicit inertials"
        )
        return model


def _describe(model: mujoco.MjModel, i: int) -> str:
    bias = int(model.actuator_biastype[i])
    if bias == int(mujoco.mjtBias.mjBIAS_AFFINE):
        return "a position servo (biastype affine)"
    if int(model.actuator_dyntype[i]) in LAGGED:
        return f"a lagged torque actuator (time constant {model.actuator_dynprm[i, 0]:g} s)"
    return "a torque motor without lag"


def _mjcf_limits(model: mujoco.MjModel) -> tuple[dict[str, float], dict[str, str]]:
    """Per joint name, the tightest torque limit the model states [N m], and what its actuator is."""
    bounds: dict[str, list[float]] = {}
    kinds: dict[str, str] = {}
    for j in range(model.njnt):
        if model.jnt_actfrclimited[j]:
            lo, hi = model.jnt_actfrcrange[j]
            bounds.setdefault(model.joint(j).name, []).append(min(-lo, hi))
    for i in range(model.nu):
        if int(model.actuator_trntype[i]) != int(mujoco.mjtTrn.mjTRN_JOINT):
            continue
        joint = model.joint(int(model.actuator_trnid[i, 0])).name
        kinds[joint] = _describe(model, i)
        gear = abs(float(model.actuator_gear[i, 0])) or 1.0
        if model.actuator_forcelimited[i]:
            lo, hi = model.actuator_forcerange[i]
            bounds.setdefault(joint, []).append(min(-lo, hi) * gear)
        plain = int(model.actuator_biastype[i]) == int(mujoco.mjtBias.mjBIAS_NONE) and int(
            model.actuator_gaintype[i]
        ) == int(mujoco.mjtGain.mjGAIN_FIXED)
        gain = abs(float(model.actuator_gainprm[i, 0])) * gear
        # a motor (no dynamics, or a filter): ctrl, or its filtered activation, times gain and gear is the torque;
        # with an integrator ctrl is the activation's rate, and only actrange bounds the torque
        follows = int(model.actuator_dyntype[i]) in (int(mujoco.mjtDyn.mjDYN_NONE), *LAGGED)
        if plain and follows and model.actuator_ctrllimited[i]:
            lo, hi = model.actuator_ctrlrange[i]
            bounds.setdefault(joint, []).append(min(-lo, hi) * gain)
        if plain and int(model.actuator_dyntype[i]) != int(mujoco.mjtDyn.mjDYN_NONE) and model.actuator_actlimited[i]:
            lo, hi = model.actuator_actrange[i]
            bounds.setdefault(joint, []).append(min(-lo, hi) * gain)
    return {j: min(b) for j, b in bounds.items() if min(b) > 0}, kinds


def read_source(path: Path, lock: tuple[str, ...] = ()) -> Source:
    """The arm in ``path`` (``.urdf``, or MJCF ``.xml``), compiled; ModelError with the reason if it cannot be.

    ``lock``: the joints the import will hold at 0 (a URDF's mimic joint may be one of them).
    """
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"no file {path}")
    notes: list[str] = []
    if path.suffix.lower() == ".urdf":
        text = _urdf_text(path, notes, lock)
        try:
            model = mujoco.MjSpec.from_string(text).compile()
        except (ValueError, RuntimeError) as exc:
            raise ModelError(f"MuJoCo cannot read the URDF {path} (meshes dropped): {exc}") from None
        effort, velocity = _urdf_limits(path)
        source = Source(path, "urdf", model, effort=effort, velocity=velocity, notes=notes)
    elif path.suffix.lower() == ".xml":
        model = _compile_mjcf(path, notes)
        effort, kinds = _mjcf_limits(model)
        source = Source(path, "mjcf", model, effort=effort, actuators=kinds, notes=notes)
    else:
        raise ModelError(f"{path}: give a .urdf or an MJCF .xml file")
    free = [
        model.joint(j).name
        for j in range(model.njnt)
        if int(model.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_FREE), int(mujoco.mjtJoint.mjJNT_BALL))
    ]
    if free:
        raise ModelError(
            f"{path}: joints {free} are free or ball joints: dic controls fixed-base arms of one-angle joints"
        )
    return source
