"""The one model file per robot: MuJoCo and Pinocchio agree on J, M and g."""

import mujoco
import numpy as np
import pytest

from dicontrol.common.errors import ConfigError
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.mujoco_model import load_mujoco_model, model_facts
from dicontrol.model.robots import ROBOTS, get_robot


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_mujoco_and_pinocchio_agree_at_random_postures(name):
    """Jacobian, inertia (with armature) and gravity agree to 1e-10 at 20 random postures."""
    spec = get_robot(name)
    m = load_mujoco_model(spec)
    d = mujoco.MjData(m)
    model = ArmModel(spec)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, spec.joints)
        d.qpos[:] = q
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mujoco.mj_jacSite(m, d, jp, jr, m.site(spec.ee_site).id)
        np.testing.assert_allclose(model.mass_matrix(q), M, atol=1e-10)
        np.testing.assert_allclose(model.gravity(q), d.qfrc_bias, atol=1e-10)
        np.testing.assert_allclose(model.jacobian6(q), np.vstack([jp, jr]), atol=1e-10)
        np.testing.assert_allclose(model.ee_position(q), d.site_xpos[m.site(spec.ee_site).id], atol=1e-12)
        np.testing.assert_allclose(model.ee_rotation(q), d.site_xmat[m.site(spec.ee_site).id].reshape(3, 3), atol=1e-12)


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_task_jacobian_is_square_and_torque_limits_match_mujoco(name):
    """Each robot's task makes J square (n x n); the agents' torque limits are MuJoCo's forcerange."""
    spec = get_robot(name)
    model = ArmModel(spec)
    assert model.task_jacobian(np.array(spec.q0)).shape == (spec.joints, spec.joints)
    m = load_mujoco_model(spec)
    assert model_facts(spec).torque_limits == tuple(m.actuator_forcerange[:, 1])


def test_unknown_robot_names_the_valid_ones():
    """An unknown robot name is refused with the list of valid names."""
    with pytest.raises(ConfigError, match="grla, panda, planar2r, planar3r"):
        get_robot("puma")


def test_an_unreadable_model_file_is_a_model_error_naming_the_file(tmp_path):
    """Both engines' parser failures become ModelError (a DicError: the CLI prints it, no traceback)."""
    from dataclasses import replace

    from dicontrol.common.errors import DicError, ModelError
    from dicontrol.model.mujoco_model import load_mujoco_model

    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><joint></body></worldbody></mujoco>")
    spec = replace(get_robot("planar3r"), model_path=bad)
    for build in (ArmModel, load_mujoco_model):
        with pytest.raises(ModelError, match=str(bad)) as exc:
            build(spec)
        assert isinstance(exc.value, DicError)
