"""Arms no one here wrote, from example-robot-data's URDFs: `dic import-model` writes a model on which MuJoCo
agrees with Pinocchio reading the URDF itself (gravity, mass matrix with the assumed armature, end effector)."""

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from dicontrol.importer.import_model import ImportOptions, import_model
from dicontrol.model.arm_file import read_arm_file
from dicontrol.model.mujoco_model import load_mujoco_model, model_facts

# (URDF under robots/, end-effector link, joints locked, joints expected)
ARMS = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0", (), 6),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand_tcp", ("panda_finger_joint1", "panda_finger_joint2"), 7),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link7", (), 7),
    "kinova": ("kinova_description/robots/kinova.urdf", "j2s6s200_end_effector", (), 6),
    "z1": ("z1_description/urdf/z1.urdf", "link06", ("jointGripper",), 6),
}


def urdf_model(path, locked):
    """Pinocchio's own reading of the URDF, locked joints held at 0."""
    full = pin.buildModelFromUrdf(str(path))
    if not locked:
        return full
    return pin.buildReducedModel(full, [full.getJointId(j) for j in locked], pin.neutral(full))


def configuration(model, angles):
    """Pinocchio's configuration vector of joint angles [rad]: a URDF's continuous joint is (cos, sin)."""
    q = []
    for joint, angle in zip(model.joints[1:], angles, strict=True):
        q += [np.cos(angle), np.sin(angle)] if joint.nq == 2 else [angle]
    return np.array(q)


@pytest.mark.parametrize("name", sorted(ARMS))
def test_the_imported_arm_is_the_urdfs_arm(robots, tmp_path, name):
    """A published URDF imports to a MuJoCo arm that agrees with Pinocchio on the URDF, at a usable start posture."""
    urdf, ee, locked, joints = ARMS[name]
    result = import_model(ImportOptions(source=robots / urdf, ee=ee, name=name, out=tmp_path, lock=locked))
    spec = read_arm_file(str(result.settings_path))
    assert spec.joints == joints and spec.name == name and spec.locked == locked
    facts = model_facts(spec)
    ref = urdf_model(robots / urdf, locked)
    assert list(facts.joint_names) == [ref.names[j] for j in range(1, ref.njoints)]
    # torque and velocity limits: the URDF's effort and velocity
    np.testing.assert_array_equal(facts.torque_limits, ref.effortLimit)
    np.testing.assert_array_equal(spec.max_velocity, ref.velocityLimit)
    m = load_mujoco_model(spec)
    ref.armature[:] = m.dof_armature  # the assumed rotor inertia, which a URDF has no place for
    rd = ref.createData()
    d = mujoco.MjData(m)
    site, frame = m.site(spec.ee_site).id, ref.getFrameId(ee)
    rng = np.random.default_rng(3)
    worst = {"gravity": 0.0, "mass": 0.0, "ee": 0.0, "rotation": 0.0}
    for q in [np.array(spec.q0)] + [rng.uniform(-np.pi, np.pi, joints) for _ in range(5)]:
        d.qpos[:] = q
        mujoco.mj_forward(m, d)
        M = np.zeros((joints, joints))
        mujoco.mj_fullM(m, d, M)
        q_ref = configuration(ref, q)
        g = pin.computeGeneralizedGravity(ref, rd, q_ref)
        M_ref = pin.crba(ref, rd, q_ref)
        M_ref = np.triu(M_ref) + np.triu(M_ref, 1).T
        pin.framesForwardKinematics(ref, rd, q_ref)
        worst["gravity"] = max(worst["gravity"], np.abs(d.qfrc_bias - g).max() / np.abs(g).max())
        worst["mass"] = max(worst["mass"], np.abs(M - M_ref).max() / np.abs(M_ref).max())
        worst["ee"] = max(worst["ee"], np.abs(d.site_xpos[site] - rd.oMf[frame].translation).max())
        worst["rotation"] = max(
            worst["rotation"], np.abs(d.site_xmat[site].reshape(3, 3) - rd.oMf[frame].rotation).max()
        )
    print(name, {k: f"{v:.1e}" for k, v in worst.items()})
    assert worst["gravity"] < 1e-12 and worst["mass"] < 1e-12
    assert worst["ee"] < 1e-12 and worst["rotation"] < 1e-12
    # and the chosen start posture is a usable one: well conditioned, gravity within half the torque limits
    assert result.condition < 20.0
    d.qpos[:] = spec.q0
    mujoco.mj_forward(m, d)
    assert np.all(np.abs(d.qfrc_bias) <= 0.5 * np.array(facts.torque_limits))


def test_our_panda_is_frankas_panda(robots, tmp_path):
    """The catalogue panda (Franka's DH table) against Franka's URDF: the same flange-to-TCP kinematics; its
    gravity within a few percent (the catalogue's link inertias are Gaz et al.'s identified ones, the URDF's
    others, and its hand's mass differs)."""
    from dicontrol.model.arm_model import ArmModel
    from dicontrol.model.robots import get_robot

    ours = ArmModel(get_robot("panda"))
    theirs = urdf_model(robots / ARMS["panda"][0], ARMS["panda"][2])
    data, tcp = theirs.createData(), theirs.getFrameId("panda_hand_tcp")
    rng = np.random.default_rng(0)
    ee, gravity = 0.0, 0.0
    for q in [np.array(get_robot("panda").q0)] + [rng.uniform(-1.5, 1.5, 7) for _ in range(10)]:
        pin.framesForwardKinematics(theirs, data, q)
        ee = max(ee, np.abs(ours.ee_position(q) - data.oMf[tcp].translation).max())
        g = pin.computeGeneralizedGravity(theirs, data, q)
        gravity = max(gravity, np.abs(ours.gravity(q) - g).max() / np.abs(g).max())
    print(f"end effector {ee:.1e} m, gravity {gravity:.1%}")
    assert ee < 1e-12 and gravity < 0.02
