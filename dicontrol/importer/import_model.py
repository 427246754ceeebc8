"""`dic import-model SOURCE --ee LINK_OR_SITE --name N --out DIR`: write DIR/N.xml and DIR/N.yaml.

N.xml is one MJCF that MuJoCo and Pinocchio both load: the source's kinematic tree and inertias (as
MuJoCo compiled them, at full precision), one torque actuator per kept joint in joint order with a
first-order lag and the source's torque limit, the joints' rotor inertia, damping and friction, and an
end-effector site. N.yaml is the arm's settings (dicontrol.model.arm_file), with every value the
import assumed rather than read listed under ``assumed``.

Where the source gives a joint no armature, damping or friction (or gives 0), the import assumes the
catalogue panda's per newton-metre of the joint's torque limit (armature 0.1 kg m^2, damping 0.5 N m s/rad
and friction 0.3 N m for 87 N m), unless an option gives a value; the actuators' time constant is 2 ms
unless ``--lag`` says otherwise. Actuators of the source are replaced (position servos included, said
aloud); what cannot be mapped is refused with a ModelError naming the element.
"""

from __future__ import annotations

import datetime
import hashlib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from dicontrol.common.errors import ModelError
from dicontrol.config.command_defaults import LAG_S
from dicontrol.importer.arm_choices import choose_posture, default_stiffness
from dicontrol.importer.mjcf_writer import Actuator, JointDynamics, write_mjcf
from dicontrol.importer.source import Source, read_source
from dicontrol.model.robot_spec import RobotSpec

# The catalogue panda's joint 1-4 values per N m of its 87 N m torque limit.
PER_NM = {"armature": 0.1 / 87.0, "damping": 0.5 / 87.0, "frictionloss": 0.3 / 87.0}
AGREEMENT = 1e-9  # MuJoCo against Pinocchio on the written file, relative: both read the same numbers


@dataclass(frozen=True)
class ImportOptions:
    """What `dic import-model` was asked (units: rad, N m, kg m^2, N m s/rad, s)."""

    source: Path
    ee: str
    name: str
    out: Path
    lock: tuple[str, ...] = ()
    keep: tuple[str, ...] | None = None
    task: tuple[str, ...] | None = None
    q0: tuple[float, ...] | None = None
    stiffness: tuple[float, ...] | None = None
    armature: float | None = None
    damping: float | None = None
    friction: float | None = None
    lag_s: float = LAG_S
    effort: float | None = None


@dataclass
class ImportResult:
    """The files written, the arm, and what the import assumed, replaced and checked."""

    model_path: Path
    settings_path: Path
    spec: RobotSpec
    assumed: dict[str, Any]
    notes: list[str] = field(default_factory=list)
    agreement: dict[str, float] = field(default_factory=dict)
    condition: float = 0.0


def _ee_site(model: mujoco.MjModel, ee: str) -> tuple[str, dict[str, tuple[str, np.ndarray, np.ndarray]]]:
    """The end-effector site to write: its name, and where it goes.

    ``ee`` names a site or a link (body) of the source. The site is written on the nearest body that
    moves with a joint (or on the link itself if none above it does), with the frame's pose relative to that
    body: Pinocchio's MJCF reader misplaces a site on a fixed body nested in another fixed body (a
    flange's tool frame, e.g. Franka's hand TCP), so the written file keeps sites off fixed bodies.
    """
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, ee)
    body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, ee)
    if site_id < 0 and body_id < 0:
        sites = [model.site(i).name for i in range(model.nsite)]
        bodies = [model.body(i).name for i in range(1, model.nbody)]
        raise ModelError(
            f"--ee {ee!r} is neither a site nor a link (body) of the source; links: {', '.join(bodies)}"
            + (f"; sites: {', '.join(sites)}" if sites else "")
        )
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    if site_id >= 0:
        b, pos, mat = int(model.site_bodyid[site_id]), d.site_xpos[site_id], d.site_xmat[site_id].reshape(3, 3)
    else:
        b, pos, mat = body_id, d.xpos[body_id], d.xmat[body_id].reshape(3, 3)
    while b > 0 and model.body_jntnum[b] == 0 and model.body_parentid[b] > 0:
        b = int(model.body_parentid[b])
    R_b = d.xmat[b].reshape(3, 3)
    rel_pos, rel_mat = R_b.T @ (pos - d.xpos[b]), R_b.T @ mat
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rel_mat.reshape(-1))
    taken = {model.body(i).name for i in range(model.nbody)} | {model.site(i).name for i in range(model.nsite)}
    name = "ee" if "ee" not in taken else f"{ee}_ee"
    return name, {name: (model.body(b).name, rel_pos, quat)}


def _joints(source: Source, lock: tuple[str, ...]) -> tuple[list[str], list[str]]:
    """(kept joints in order, all joints): every joint not locked must be a hinge."""
    model = source.model
    names = [model.joint(j).name for j in range(model.njnt)]
    if "" in names or len(set(names)) != len(names):
        unnamed = [j for j, n in enumerate(names) if not n]
        twice = sorted({n for n in names if n and names.count(n) > 1})
        raise ModelError(
            f"{source.path}: every joint needs a name of its own (the agents and the settings file "
            f"name them): "
            + "; ".join(
                ([f"joints {unnamed} have none"] if unnamed else []) + ([f"{twice} are used twice"] if twice else [])
            )
        )
    unknown = [j for j in lock if j not in names]
    if unknown:
        raise ModelError(f"--lock {','.join(unknown)}: no such joint in {source.path}; joints: {', '.join(names)}")
    hinge = int(mujoco.mjtJoint.mjJNT_HINGE)
    others = [n for j, n in enumerate(names) if int(model.jnt_type[j]) != hinge and n not in lock]
    if others:
        raise ModelError(
            f"joints {others} of {source.path} are not hinges (e.g. a gripper's slides): dic drives "
            f"one-angle joints; lock them with --lock {','.join(others)}"
        )
    for j, n in enumerate(names):
        if n not in lock and abs(float(model.qpos0[model.jnt_qposadr[j]])) > 0:
            raise ModelError(
                f"joint {n!r} of {source.path} has a reference angle (ref) of "
                f"{float(model.qpos0[model.jnt_qposadr[j]]):g}: dic's angles count from the joint's zero"
            )
    kept = [n for n in names if n not in lock]
    if not kept:
        raise ModelError(f"{source.path}: no joint is left to control")
    return kept, names


def _urdf_joint_names(path: Path) -> list[str]:
    """Every joint of a URDF by name (read before MuJoCo, so that --keep may lock a mimic joint); [] for MJCF."""
    if path.suffix.lower() != ".urdf":
        return []
    import xml.etree.ElementTree as ET

    try:
        return [str(j.get("name")) for j in ET.parse(path).getroot().iter("joint")]
    except (OSError, ET.ParseError) as exc:
        raise ModelError(f"cannot read the URDF {path}: {exc}") from None


def _coupled(source: Source) -> list[str]:
    """What ties joints together in the source (equality constraints, tendons): not written."""
    model, dropped = source.model, []
    for e in range(model.neq):
        dropped.append(f"equality {model.eq(e).name or e!r}")
    for t in range(model.ntendon):
        dropped.append(f"tendon {model.tendon(t).name or t!r}")
    return dropped


def import_model(opts: ImportOptions) -> ImportResult:
    """Read the source, write N.xml and N.yaml into ``opts.out``, check them; ModelError on what cannot be mapped."""
    if not opts.name.replace("_", "").replace("-", "").isalnum():
        raise ModelError(f"--name {opts.name!r}: letters, digits, '-' and '_' only (it names the files)")
    if not opts.lag_s > 0:
        raise ModelError(f"--lag {opts.lag_s!r}: the actuators' time constant must be above 0 s")
    if opts.keep is not None and opts.lock:
        raise ModelError("give the joints to keep (--keep) or those to lock (--lock), not both")
    lock = opts.lock
    if opts.keep is not None:
        everything = read_source(opts.source, tuple(_urdf_joint_names(opts.source)))
        names = [everything.model.joint(j).name for j in range(everything.model.njnt)]
        unknown = [j for j in opts.keep if j not in names]
        if unknown:
            raise ModelError(f"--keep {','.join(unknown)}: no such joint in {opts.source}; joints: {', '.join(names)}")
        lock = tuple(n for n in names if n not in opts.keep)
    opts = replace(opts, lock=lock, keep=None)
    source = read_source(opts.source, opts.lock)
    model = source.model
    kept, names = _joints(source, opts.lock)
    notes = list(source.notes)
    ties = _coupled(source)
    if ties:
        notes.append(f"dropped {', '.join(ties)}: dic drives every joint on its own")
    site, extra_sites = _ee_site(model, opts.ee)
    assumed: dict[str, Any] = {}
    limits: dict[str, float] = {}
    no_limit = []
    for j in kept:
        if j in source.effort:
            limits[j] = source.effort[j]
        elif opts.effort is not None and opts.effort > 0:
            limits[j] = opts.effort
            assumed.setdefault("torque_limit_nm", {})[j] = opts.effort
        else:
            no_limit.append(j)
    if no_limit:
        raise ModelError(
            f"joints {no_limit} of {opts.source} have no torque limit (URDF effort, MJCF forcerange, "
            f"ctrlrange or actuatorfrcrange): give one with --effort N_M"
        )
    dynamics: dict[str, JointDynamics] = {}
    given = {"armature": opts.armature, "damping": opts.damping, "frictionloss": opts.friction}
    for j in names:
        dof = int(model.jnt_dofadr[model.joint(j).id])
        read = {
            "armature": float(model.dof_armature[dof]),
            "damping": float(model.dof_damping[dof]),
            "frictionloss": float(model.dof_frictionloss[dof]),
        }
        values: dict[str, float] = {}
        for key, value in read.items():
            if value > 0 or j not in kept:
                values[key] = value
                continue
            option = given[key]
            values[key] = option if option is not None else round(PER_NM[key] * limits[j], 6)
            assumed.setdefault(key, {})[j] = values[key]
        if float(model.jnt_stiffness[model.joint(j).id]) != 0:
            notes.append(f"dropped joint {j!r}'s spring (stiffness {float(model.jnt_stiffness[model.joint(j).id]):g})")
        dynamics[j] = JointDynamics(**values)
    replaced = {j: what for j, what in source.actuators.items() if j in kept and "position servo" in what}
    if replaced:
        notes.append("replaced the position servos of " + ", ".join(replaced) + " with torque actuators")
    if opts.lag_s == LAG_S:
        assumed["actuator_lag_s"] = LAG_S
    actuators = [Actuator(j, limits[j], opts.lag_s) for j in kept]
    comment = (
        f"{opts.name}: written by dic import-model from {opts.source.name}. Torque actuators with a "
        f"first-order lag (dyntype filter, time constant in s) and their limit (forcerange, N m); "
        f"armature kg m^2, damping N m s/rad, frictionloss N m; assumed values are listed in "
        f"{opts.name}.yaml."
    )
    text = write_mjcf(model, opts.name, dynamics, actuators, extra_sites, comment=comment)
    try:
        mujoco.MjModel.from_xml_string(text)
    except (ValueError, RuntimeError) as exc:
        raise ModelError(f"the model written from {opts.source} does not compile in MuJoCo: {exc}") from None
    opts.out.mkdir(parents=True, exist_ok=True)
    model_path = (opts.out / f"{opts.name}.xml").resolve()
    model_path.write_text(text)
    n = len(kept)
    probe = RobotSpec(
        name=opts.name,
        model_path=model_path,
        ee_site=site,
        task=tuple(f"q{i}" for i in range(n)),
        q0=(0.0,) * n,
        stiffness=(1.0,) * n,
        locked=tuple(opts.lock),
    )
    from dicontrol.model.mujoco_model import model_facts

    facts = model_facts(probe)
    task, extra, q0, _ = choose_posture(probe, facts.torque_limits, facts.joint_limits, opts.task, opts.q0)
    if opts.q0 is None:
        assumed["q0"] = "chosen: the best-conditioned task Jacobian of seeded postures within the limits"
    if opts.task is None:
        assumed["task"] = "6 joints: the pose; 7: the pose and q2, the third joint's angle (as the catalogue panda)"
    stiffness = opts.stiffness if opts.stiffness is not None else default_stiffness(task)
    if opts.stiffness is None:
        assumed["stiffness"] = "the catalogue panda's: 800 N/m, 40 N m/rad, 20 N m/rad on a joint angle"
    velocity = [source.velocity[j] for j in kept if j in source.velocity]
    max_velocity = tuple(velocity) if len(velocity) == len(kept) else None
    if velocity and max_velocity is None:
        notes.append("velocity limits are given for some joints only: every joint takes the default")
    spec = RobotSpec(
        name=opts.name,
        model_path=model_path,
        ee_site=site,
        task=task,
        q0=q0,
        stiffness=tuple(stiffness),
        extra=extra,
        locked=tuple(opts.lock),
        max_velocity=max_velocity,
        source=f"imported by dic import-model from {opts.source.name}",
    )
    from dicontrol.model.arm_file import write_arm_file

    settings_path = opts.out / f"{opts.name}.yaml"
    imported = {
        "from": str(opts.source),
        "sha256": hashlib.sha256(opts.source.read_bytes()).hexdigest(),
        "on": datetime.date.today().isoformat(),
        "ee": opts.ee,
        "notes": notes,
    }
    write_arm_file(settings_path, spec, assumed, imported)
    from dicontrol.model.arm_file import read_arm_file

    spec = read_arm_file(str(settings_path))
    agreement = engines_agree(spec)
    worst = max(agreement.values())
    if worst > AGREEMENT:
        raise ModelError(
            f"MuJoCo and Pinocchio disagree on the written {model_path.name} by {worst:.2g} "
            f"(relative; {agreement}): not an arm both engines read alike"
        )
    from dicontrol.model.arm_model import ArmModel

    cond = float(np.linalg.cond(ArmModel(spec).task_jacobian(np.array(spec.q0))))
    return ImportResult(model_path, settings_path, spec, assumed, notes, agreement, cond)


def engines_agree(spec: RobotSpec, samples: int = 5, seed: int = 1) -> dict[str, float]:
    """Largest relative difference, MuJoCo against Pinocchio on ``spec``'s model, of the gravity torque, the
    mass matrix (with armature) and the end-effector position, over q0 and seeded postures."""
    from dicontrol.model.arm_model import ArmModel
    from dicontrol.model.mujoco_model import load_mujoco_model

    arm, m = ArmModel(spec), load_mujoco_model(spec)
    d = mujoco.MjData(m)
    site = m.site(spec.ee_site).id
    rng = np.random.default_rng(seed)
    out = {"gravity": 0.0, "mass_matrix": 0.0, "ee_position": 0.0}
    postures = [np.array(spec.q0)] + [rng.uniform(-np.pi, np.pi, spec.joints) for _ in range(samples)]
    for q in postures:
        d.qpos[:] = q
        d.qvel[:] = 0.0
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        g_pin, M_pin, x_pin = arm.gravity(q), arm.mass_matrix(q), arm.ee_position(q)
        out["gravity"] = max(out["gravity"], float(np.abs(d.qfrc_bias - g_pin).max() / max(np.abs(g_pin).max(), 1.0)))
        out["mass_matrix"] = max(out["mass_matrix"], float(np.abs(M - M_pin).max() / np.abs(M_pin).max()))
        out["ee_position"] = max(out["ee_position"], float(np.abs(d.site_xpos[site] - x_pin).max()))
    return out


def summary(result: ImportResult) -> list[str]:
    """What `dic import-model` prints: the files, the arm, what was assumed and replaced, the agreement."""
    s = result.spec
    lines = [
        f"import-model: wrote {result.model_path} and {result.settings_path}",
        f"  {s.name}: {s.joints} joints, end effector at site {s.ee_site!r}, task {', '.join(s.task)}"
        + (f" (extra coordinate {s.extra})" if s.extra else ""),
        f"  q0 {list(s.q0)} rad (cond(J) {result.condition:.1f}); stiffness {list(s.stiffness)}",
    ]
    if s.locked:
        lines.append(f"  locked at 0: {', '.join(s.locked)}")
    for note in result.notes:
        lines.append(f"  note: {note}")
    for key, value in result.assumed.items():
        lines.append(f"  assumed {key}: {value}")
    a = result.agreement
    lines.append(
        f"  MuJoCo against Pinocchio on the written file: gravity {a['gravity']:.1e}, mass matrix "
        f"{a['mass_matrix']:.1e} (relative), end effector {a['ee_position']:.1e} m"
    )
    lines.append(f"  try: dic up --robot {result.settings_path}")
    return lines
