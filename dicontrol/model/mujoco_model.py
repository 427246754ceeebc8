"""The one reader of a robot's model file: MuJoCo compiles it, and everything about its joints and actuators
is read from the compiled model, never from the XML text (so ``<default>`` classes and ``<include>`` count).

The plant drives each joint with a torque actuator and the agents, the drives and the orchestrator take
their limits from it, so a model is refused, with a ``ModelError`` naming the rule it breaks, unless:

- every joint is a hinge (one angle [rad]), and there are as many as the catalogue says;
- there is one actuator per joint, and actuator i drives joint i (``joint=`` transmission, gear 1);
- each actuator is a plain torque: fixed gain 1, no bias (a ``<position>`` servo or a ``biastype="affine"``
  actuator would turn the agents' torques into set-points);
- each actuator has a first-order lag, ``dyntype="filter"`` (or ``filterexact``) with a time constant
  ``dynprm[0]`` > 0 [s]: the plant starts it holding gravity;
- each joint has a torque limit [N m] > 0: the tightest of the actuator's ``forcerange``, its ``ctrlrange``
  and ``actrange`` (with a filter and gain 1 the torque follows ctrl) and the joint's ``actuatorfrcrange``;
- the end-effector site exists.
"""

from __future__ import annotations

import functools
import hashlib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from dicontrol.common.errors import ModelError
from dicontrol.model.contact_model import add_surfaces, tune_pairs
from dicontrol.model.robot_spec import RobotSpec
from dicontrol.model.surfaces import DEFAULT_TIP_RADIUS, Surface

LAGGED = (int(mujoco.mjtDyn.mjDYN_FILTER), int(mujoco.mjtDyn.mjDYN_FILTEREXACT))  # first-order lag dynamics


@dataclass(frozen=True)
class ModelFacts:
    """What the parts read from a compiled model, per active joint in joint order.

    Attributes:
        joint_names: The joints' names, shape (n,).
        torque_limits: Each joint's torque limit [N m] > 0, shape (n,).
        joint_limits: Each joint's position limits (low, high) [rad], or None where it has none, shape (n,).
        actuator_lag_s: Each actuator's first-order time constant [s], shape (n,).
    """

    joint_names: tuple[str, ...]
    torque_limits: tuple[float, ...]
    joint_limits: tuple[tuple[float, float] | None, ...]
    actuator_lag_s: tuple[float, ...]


def load_mujoco_model(
    spec: RobotSpec,
    surfaces: tuple[Surface, ...] = (),
    tip_radius: float = DEFAULT_TIP_RADIUS,
    timestep: float | None = None,
) -> mujoco.MjModel:
    """The robot's model file compiled by MuJoCo, with ``spec.locked`` joints removed (held at 0), and the
    ``surfaces`` the arm may touch with a tip sphere of ``tip_radius`` [m] and its links (contact_model.py),
    integrated at ``timestep`` [s] (None: the file's; the contacts are tuned to it).

    A removed joint welds its child body to its parent at the joint's zero, as
    Pinocchio's buildReducedModel does with the neutral configuration.
    """
    try:
        if not spec.locked and not surfaces:
            plain = mujoco.MjModel.from_xml_path(str(spec.model_path))
            if timestep is not None:
                plain.opt.timestep = timestep
            return plain
        mj = mujoco.MjSpec.from_file(str(spec.model_path))
    except (ValueError, RuntimeError, OSError) as exc:  # MuJoCo's parser errors, or no such file
        raise ModelError(f"MuJoCo cannot read the model file {spec.model_path}: {exc}") from None
    names = {j.name for j in mj.joints}
    missing = [j for j in spec.locked if j not in names]
    if missing:
        raise ModelError(f"{spec.model_path} has no joints {missing} to lock")
    for act in list(mj.actuators):
        if act.target in spec.locked:
            mj.delete(act)
    for name in spec.locked:
        mj.delete(mj.joint(name))
    try:
        if timestep is not None:
            mj.option.timestep = timestep
        pairs = add_surfaces(mj, surfaces, tip_radius, spec.ee_site)
        model = mj.compile()
    except (ValueError, RuntimeError) as exc:
        what = [f"{list(spec.locked)} locked"] * bool(spec.locked) + [f"{len(surfaces)} surfaces"] * bool(surfaces)
        raise ModelError(f"MuJoCo cannot compile {spec.model_path} with {' and '.join(what)}: {exc}") from None
    tune_pairs(model, surfaces, pairs)
    return model


def _name(model: mujoco.MjModel, obj: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, obj, i) or f"#{i}"


def check_model(model: mujoco.MjModel, spec: RobotSpec) -> ModelFacts:
    """The facts of a compiled model, or a ModelError naming the rule it breaks (module docstring)."""
    where = f"{spec.model_path}"
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, spec.ee_site) < 0:
        raise ModelError(f"{where}: no end-effector site {spec.ee_site!r} (rule: the end effector is a site)")
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    for j in range(model.njnt):
        if int(model.jnt_type[j]) != hinge:
            kind = mujoco.mjtJoint(int(model.jnt_type[j])).name.removeprefix("mjJNT_").lower()
            raise ModelError(
                f"{where}: joint {_name(model, mujoco.mjtObj.mjOBJ_JOINT, j)!r} is a {kind} joint "
                f"(rule: every joint is a hinge, one angle each)"
            )
    n = model.njnt
    if n != spec.joints:
        raise ModelError(f"{where}: {n} joints, the arm's settings say {spec.joints} (rule: one agent per joint)")
    if model.nu != n:
        raise ModelError(f"{where}: {model.nu} actuators for {n} joints (rule: one torque actuator per joint)")
    joint_obj, act_obj = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_ACTUATOR
    lags, limits = [], []
    for i in range(n):
        act = repr(_name(model, act_obj, i))
        if int(model.actuator_trntype[i]) != int(mujoco.mjtTrn.mjTRN_JOINT) or int(model.actuator_trnid[i, 0]) != i:
            target = (
                repr(_name(model, joint_obj, int(model.actuator_trnid[i, 0])))
                if int(model.actuator_trntype[i]) == int(mujoco.mjtTrn.mjTRN_JOINT)
                else "no joint"
            )
            raise ModelError(
                f"{where}: actuator {i} ({act}) drives {target}, not joint {i} "
                f"({_name(model, joint_obj, i)!r}) (rule: actuator i drives joint i)"
            )
        if int(model.actuator_biastype[i]) != int(mujoco.mjtBias.mjBIAS_NONE):
            bias = mujoco.mjtBias(int(model.actuator_biastype[i])).name.removeprefix("mjBIAS_").lower()
            raise ModelError(
                f"{where}: actuator {act} has biastype {bias} (a position servo, e.g. <position>) "
                f"(rule: each actuator is a plain torque; `dic import-model` replaces servos)"
            )
        if (
            int(model.actuator_gaintype[i]) != int(mujoco.mjtGain.mjGAIN_FIXED)
            or model.actuator_gainprm[i, 0] != 1.0
            or model.actuator_gear[i, 0] != 1.0
        ):
            raise ModelError(
                f"{where}: actuator {act} has gain {model.actuator_gainprm[i, 0]:g} and gear "
                f"{model.actuator_gear[i, 0]:g} (rule: each actuator is a plain torque, gain 1 and "
                f"gear 1)"
            )
        lag = float(model.actuator_dynprm[i, 0])
        if int(model.actuator_dyntype[i]) not in LAGGED or not lag > 0:
            raise ModelError(
                f'{where}: actuator {act} has no first-order lag (rule: dyntype="filter" with '
                f'dynprm > 0, the actuator\'s time constant; e.g. <general dyntype="filter" '
                f'dynprm="0.002" .../>)'
            )
        lags.append(lag)
        bounds = []
        if model.actuator_forcelimited[i]:
            bounds.append(tuple(model.actuator_forcerange[i]))
        if model.actuator_ctrllimited[i]:  # with a filter and gain 1 the torque follows ctrl: ctrlrange bounds it
            bounds.append(tuple(model.actuator_ctrlrange[i]))
        if model.actuator_actlimited[i]:
            bounds.append(tuple(model.actuator_actrange[i]))
        if model.jnt_actfrclimited[i]:
            bounds.append(tuple(model.jnt_actfrcrange[i]))
        limit = min((min(-lo, hi) for lo, hi in bounds), default=0.0)
        if not limit > 0:
            raise ModelError(
                f"{where}: joint {_name(model, joint_obj, i)!r} has no torque limit above zero "
                f"(rule: a forcerange, ctrlrange, actrange or actuatorfrcrange from below 0 to above 0 "
                f"[N m])"
            )
        limits.append(float(limit))
    ranges: list[tuple[float, float] | None] = []
    for j in range(n):
        if not model.jnt_limited[j]:
            ranges.append(None)
            continue
        lo, hi = (float(v) for v in model.jnt_range[j])
        if not lo < hi:
            raise ModelError(
                f"{where}: joint {_name(model, joint_obj, j)!r} has range {lo:g} {hi:g}, low not below high"
            )
        ranges.append((lo, hi))
    return ModelFacts(
        joint_names=tuple(_name(model, joint_obj, j) for j in range(n)),
        torque_limits=tuple(limits),
        joint_limits=tuple(ranges),
        actuator_lag_s=tuple(lags),
    )


@functools.lru_cache(maxsize=32)
def _facts(spec: RobotSpec, stamp: tuple[tuple[str, int], ...]) -> ModelFacts:
    return check_model(load_mujoco_model(spec), spec)


def model_facts(spec: RobotSpec) -> ModelFacts:
    """The checked facts of ``spec``'s model (compiled once per process and robot, again when one of its
    files changes)."""
    stamp = []
    for p in model_files(spec.model_path):
        try:
            stamp.append((str(p), p.stat().st_mtime_ns))
        except OSError:
            stamp.append((str(p), -1))  # MuJoCo's reading says what is missing
    return _facts(spec, tuple(stamp))


def model_files(path: Path) -> list[Path]:
    """The files a model is made of: the file, every file it ``<include>``s (recursively), and the asset
    files (meshes, textures, height fields, skins) they name, each once, in the order found."""
    seen: list[Path] = []

    def visit(p: Path, base: Path, dirs: dict[str, Path]) -> None:
        p = p.resolve()
        if p in seen:
            return
        seen.append(p)
        try:
            root = ET.parse(p).getroot()
        except (OSError, ET.ParseError) as exc:
            raise ModelError(f"cannot read the model file {p}: {exc}") from None
        for compiler in root.iter("compiler"):
            for attr in ("assetdir", "meshdir", "texturedir"):
                if compiler.get(attr) is not None:
                    dirs = {**dirs, attr: base / str(compiler.get(attr))}
        for el in root.iter():
            file = el.get("file")
            if file is None:
                continue
            if el.tag == "include":
                visit(base / file, base, dirs)
                continue
            kind = "meshdir" if el.tag in ("mesh", "skin", "hfield") else "texturedir" if el.tag == "texture" else ""
            folder = dirs.get(kind, dirs.get("assetdir", base))
            asset = (folder / file).resolve()
            if asset not in seen:
                seen.append(asset)
        for el in root.iter("texture"):  # a cube texture's six faces
            folder = dirs.get("texturedir", dirs.get("assetdir", base))
            for side in ("fileright", "fileleft", "fileup", "filedown", "filefront", "fileback"):
                if el.get(side) is not None and (folder / str(el.get(side))).resolve() not in seen:
                    seen.append((folder / str(el.get(side))).resolve())

    visit(path, path.resolve().parent, {})
    return seen


def model_sha256(spec: RobotSpec) -> str:
    """SHA-256, hex, of everything the robot's model is made of (``model_files``: the file, its includes, its
    assets), each file's name relative to the model's folder and its bytes, and of the arm's settings the
    parts act on (ee site, task, extra coordinate, q0, stiffness, locked joints, velocity limits): parts on
    other hosts check with it that they simulate and control the same arm."""
    import json

    base = spec.model_path.resolve().parent
    digest = hashlib.sha256()
    settings = {k: getattr(spec, k) for k in ("ee_site", "task", "extra", "q0", "stiffness", "locked", "max_velocity")}
    digest.update(json.dumps(settings, sort_keys=True).encode() + b"\0")
    for p in model_files(spec.model_path):
        try:
            data = p.read_bytes()
        except OSError as exc:
            raise ModelError(f"cannot read {p}, a file of the model {spec.model_path}: {exc}") from None
        name = p.relative_to(base).as_posix() if p.is_relative_to(base) else p.as_posix()
        digest.update(f"{name}\0{len(data)}\0".encode())
        digest.update(data)
    return digest.hexdigest()


def joint_torque_limits(spec: RobotSpec) -> np.ndarray:
    """Each joint's torque limit [N m], shape (n,) (``ModelFacts.torque_limits`` as an array)."""
    return np.array(model_facts(spec).torque_limits)
