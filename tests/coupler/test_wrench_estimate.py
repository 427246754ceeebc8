"""The wrench estimate inverts tau_ext = J^T w exactly, and reports what no tip wrench explains."""

import numpy as np
import pytest

from coupler.wrench_estimate import estimate_wrench
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot


@pytest.mark.parametrize("robot", ["planar3r", "panda", "grla"])
def test_round_trip(robot):
    """A tip wrench mapped to joint torques by J^T is estimated back exactly, with no residual."""
    arm = ArmModel(get_robot(robot))
    q = np.array(arm.spec.q0) + 0.05
    J6 = arm.jacobian6(q)
    task = arm.task_space
    wrench = task.to_wrench(np.array([0.0 if c.startswith("q") else 3.0 + i for i, c in enumerate(task.names)]))
    got, residual = estimate_wrench(arm.task_jacobian(q), task, J6.T @ wrench)
    assert np.allclose(got, wrench, atol=1e-9) and np.allclose(residual, 0.0, atol=1e-9)


def test_torque_no_tip_wrench_explains():
    """panda's extra coordinate q2: a torque on joint 2 alone is residual, not a wrench."""
    arm = ArmModel(get_robot("panda"))
    q = np.array(arm.spec.q0)
    tau = np.zeros(arm.n)
    tau[2] = 1.5
    wrench, residual = estimate_wrench(arm.task_jacobian(q), arm.task_space, tau)
    J = arm.task_jacobian(q)
    # what the solve says exactly: J^T [w; r] = tau, the wrench part in the loadable coordinates
    w = np.linalg.solve(J.T, tau)
    assert residual[0] == pytest.approx(w[-1]) and abs(residual[0]) > 0.1
    assert np.allclose(wrench, arm.task_space.to_wrench(np.append(w[:-1], 0.0)))
