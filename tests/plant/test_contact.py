"""The arm pressing a surface, in process: the force two springs in series give, and the wrench the joints'
torque sensors estimate equal to the one that acts (a surface's, or one applied at the tip)."""

import numpy as np
import pytest

from coupler.contact import contact_force
from dicontrol.launch.in_process import InProcessSystem
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot
from orchestrator.resolve import resolve_config

DEPTH, K_WALL = 0.01, 20000.0


@pytest.mark.parametrize("pd_loop", ["drive", "agent"])
def test_press_into_a_soft_wall(pd_loop):
    """planar3r's equilibrium 10 mm behind a frictionless wall of 20 kN/m: F = K_x K_w / (K_x + K_w) depth."""
    spec = get_robot("planar3r")
    tip = ArmModel(spec).ee_position(np.array(spec.q0))
    wall = f"wall:normal=-x,offset={tip[0] + 0.005 - DEPTH},stiffness={K_WALL},damping=20,friction=0"
    cfg = resolve_config(
        "planar3r", pd_loop=pd_loop, stiffness_correction=True, environment=(wall,), estimate_rate_hz=100.0
    )
    system = InProcessSystem(cfg)
    system.run(2000)
    wrench, depth, contacts = system.sim.contact()
    predicted, _ = contact_force(cfg.stiffness[0], K_WALL, DEPTH)
    assert contacts == 1
    assert -wrench[0] == pytest.approx(predicted, rel=2e-3), (wrench, predicted)
    assert depth[0] == pytest.approx(predicted / K_WALL, rel=2e-3)
    est = system.orchestrator.estimate
    assert est is not None and est.k >= 1990
    assert np.allclose(est.force, wrench[:3], atol=0.01 * predicted), (est, wrench)


def test_estimate_of_an_applied_wrench():
    """panda, a wrench applied at the tip: the estimate from the seven torque sensors is that wrench."""
    cfg = resolve_config("panda", pd_loop="drive")
    system = InProcessSystem(cfg)
    force, torque = np.array([4.0, -3.0, 5.0]), np.array([0.2, 0.0, -0.3])
    system.plant.pending_wrench = (force, torque)
    system.run(1500)
    est = system.orchestrator.estimate
    assert est is not None
    assert np.allclose(est.force, force, atol=0.02 * np.linalg.norm(force)), est
    assert np.allclose(est.torque, torque, atol=0.02), est
    residual = system.orchestrator.estimate_residual
    assert len(residual) == 1 and abs(residual[0]) < 0.05  # nothing on joint 2 but the tip wrench's share


def test_press_a_rigid_wall_after_an_approach():
    """A rigid wall (no stiffness): the equilibrium moved 5 mm behind it from 5 mm in front, through the set
    filter; the force is K_x depth (the arm alone is the spring) and the tip barely enters the wall."""
    from dicontrol.protocol.wire import decode_map, encode_map

    spec = get_robot("planar3r")
    tip = ArmModel(spec).ee_position(np.array(spec.q0))
    wall = f"wall:normal=-x,offset={tip[0] + 0.005 + 0.005},friction=0"
    cfg = resolve_config("planar3r", pd_loop="drive", stiffness_correction=True, environment=(wall,))
    system = InProcessSystem(cfg)
    system.run(100)
    # the sphere 5 mm in front: its centre to 5 mm behind that, its surface 5 mm into the wall
    [(_, reply)] = system.orchestrator._on_set("set", encode_map({"pose": [tip[0] + 0.010, tip[1], tip[2]]}))
    assert decode_map(reply, "reply")["ok"]
    system.run(3000)
    wrench, depth, contacts = system.sim.contact()
    assert contacts == 1
    assert -wrench[0] == pytest.approx(cfg.stiffness[0] * 0.005, rel=5e-3), wrench
    assert 0 < depth[0] < 1e-4  # rigid: a fraction of a tenth of a millimetre
