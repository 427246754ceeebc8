"""Cartesian targets: a pose is solved to a posture the arm then holds, or refused with the reason."""

import numpy as np
import pytest

from dicontrol.common.errors import DicError
from dicontrol.launch.in_process import InProcessSystem
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.mujoco_model import model_facts
from dicontrol.model.robots import get_robot
from dicontrol.protocol.wire import decode_map, encode_map
from orchestrator.posture import solve_pose
from orchestrator.resolve import resolve_config


def _solve(robot, pose):
    spec = get_robot(robot)
    return solve_pose(ArmModel(spec), pose, np.array(spec.q0), model_facts(spec).joint_limits)


def test_position_keeps_orientation_and_extra_coordinate():
    """A position alone is reached keeping the tip's orientation and the extra coordinate as they were."""
    spec = get_robot("panda")
    arm = ArmModel(spec)
    q = _solve("panda", (0.5, 0.1, 0.35))
    assert np.allclose(arm.ee_position(q), [0.5, 0.1, 0.35], atol=1e-9)
    assert np.allclose(arm.ee_rotation(q), arm.ee_rotation(np.array(spec.q0)), atol=1e-9)
    assert q[2] == pytest.approx(spec.q0[2])  # the extra coordinate q2 keeps its value


def test_full_pose():
    """A full pose, position and rotation vector, is reached with that orientation."""
    arm = ArmModel(get_robot("panda"))
    r = np.array([np.pi, 0.0, 0.0])
    q = _solve("panda", (0.45, 0.0, 0.4, *r))
    import pinocchio as pin

    assert np.allclose(arm.ee_rotation(q), pin.exp3(r), atol=1e-9)


@pytest.mark.parametrize(
    "robot, pose, reason",
    [
        ("panda", (2.0, 0.0, 0.4), "is out of reach"),
        ("planar3r", (0.9, 0.1, 1.0), "does not set y"),
        ("planar3r", (0.9, 0.0, 1.0, 0.3, 0.0, 0.0), "cannot set that orientation"),
        ("panda", (0.5, 0.0), "a pose is 3 numbers"),
    ],
)
def test_refused_with_the_reason(robot, pose, reason):
    """A pose out of reach, of a coordinate the arm does not set, or of the wrong length is refused with the reason."""
    with pytest.raises(DicError, match=reason):
        _solve(robot, pose)


def test_the_arm_goes_there():
    """planar3r in process: a pose request moves the tip there (the set filter, then the rows), reply with q0."""
    cfg = resolve_config("planar3r", pd_loop="drive")
    system = InProcessSystem(cfg)
    system.run(100)
    [(_, payload)] = system.orchestrator._on_set("set", encode_map({"pose": [0.9, 0.0, 1.0]}))
    reply = decode_map(payload, "reply")
    assert reply["ok"] and len(reply["q0"]) == 3
    system.run(3000)
    pos, _ = system.sim.ee_pose()
    assert np.allclose(pos, [0.9, 0.0, 1.0], atol=2e-4), pos
    [(_, payload)] = system.orchestrator._on_set("set", encode_map({"pose": [3.0, 0.0, 1.0]}))
    reply = decode_map(payload, "reply")
    assert not reply["ok"] and "out of reach" in reply["error"]
