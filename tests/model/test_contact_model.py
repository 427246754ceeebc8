"""MuJoCo's contact tuned to a surface's own law: force = stiffness * penetration + damping * rate, in N."""

import mujoco
import numpy as np
import pytest

from dicontrol.model.arm_model import ArmModel
from dicontrol.model.contact_model import TIP_GEOM, contact_wrench
from dicontrol.model.mujoco_model import load_mujoco_model
from dicontrol.model.robots import get_robot
from dicontrol.model.surfaces import parse_surface

K_WALL, B_WALL, RADIUS, DEPTH = 20000.0, 50.0, 0.005, 0.002


def _pressed(robot: str, normal: str, rate: float):
    """The robot at q0 with a wall (no friction) DEPTH into its tip sphere, the tip moving into it at ``rate``
    [m/s]; returns (model, data, site, body, surface)."""
    spec = get_robot(robot)
    q0 = np.array(spec.q0)
    tip = ArmModel(spec).ee_position(q0)
    axis, sign = "xyz".index(normal[1]), 1.0 if normal[0] == "+" else -1.0
    offset = tip[axis] - sign * (RADIUS - DEPTH)
    surface = parse_surface(f"wall:normal={normal},offset={offset},stiffness={K_WALL},damping={B_WALL},friction=0")
    model = load_mujoco_model(spec, (surface,), RADIUS, timestep=0.0005)
    data = mujoco.MjData(model)
    site = model.site(spec.ee_site).id
    body = int(model.site_bodyid[site])
    data.qpos[:] = q0
    mujoco.mj_forward(model, data)
    jac = np.zeros((3, model.nv))
    mujoco.mj_jacSite(model, data, jac, None, site)
    data.qvel[:] = np.linalg.pinv(jac[[axis]]) @ np.array([-sign * rate])  # into the wall: against its normal
    data.act[:] = data.qfrc_bias  # the actuators hold gravity, as the plant starts them
    mujoco.mj_forward(model, data)
    return model, data, site, body, surface


@pytest.mark.parametrize("robot, normal", [("planar3r", "-x"), ("panda", "+z"), ("planar2r", "-x")])
@pytest.mark.parametrize("rate", [0.0, 0.02])
def test_force_is_the_surfaces_law(robot, normal, rate):
    """A pressed tip feels stiffness * depth + damping * rate along the surface's normal, within 0.05 %."""
    model, data, site, body, surface = _pressed(robot, normal, rate)
    assert surface.penetration(data.site_xpos[site], RADIUS) == pytest.approx(DEPTH, abs=1e-12)
    wrench = contact_wrench(model, data, body, site)
    expected = (K_WALL * DEPTH + B_WALL * rate) * np.array(surface.normal_vector())  # pushes along the normal
    assert np.allclose(wrench[:3], expected, rtol=5e-4, atol=0), wrench  # within 0.05 %


def test_end_effector_touches_with_its_sphere_only():
    """The end effector's body touches with the tip sphere; its own geoms (which enclose the site) do not."""
    model, data, *_ = _pressed("panda", "+z", 0.0)
    tip = model.geom(TIP_GEOM).id
    own = [g for g in range(model.ngeom) if model.geom_bodyid[g] == model.geom_bodyid[tip]]
    paired = {int(g) for g in model.pair_geom1} | {int(g) for g in model.pair_geom2}
    assert tip in paired and not (set(own) - {tip}) & paired


def test_no_surfaces_no_change():
    """Without surfaces the loaded model is the file's own: no contact pairs and no added geoms."""
    spec = get_robot("planar3r")
    plain = load_mujoco_model(spec)
    assert plain.npair == 0 and plain.ngeom == mujoco.MjModel.from_xml_path(str(spec.model_path)).ngeom
