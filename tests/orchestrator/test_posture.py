"""Posture search over the self-motion (section 2), on the real Pinocchio model."""

import numpy as np
import pytest

from dicontrol.common.errors import ConfigError, DicError
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot
from orchestrator.posture import optimize_posture, solve_task_pose


@pytest.mark.parametrize("objective", ["pd-error", "coupling"])
def test_each_objective_finds_the_optimum_an_independent_search_finds(objective):
    """The grid search along the self-motion lands where an independent search over phi does.

    The independent search knows nothing of the answer: a coarse scan of phi over the whole span the optimizer
    searches (IK continued from q0, cond(J) below the bound), then Brent within one scan step of the scan's
    best. The two share only the inverse kinematics (tested below); the end effector stays put.
    """
    from scipy.optimize import minimize_scalar

    from dicontrol.config.command_defaults import MAX_CONDITION
    from orchestrator.posture import posture_objectives

    model = ArmModel(get_robot("planar3r"))
    q0 = np.array([0.5, -1.2, 0.6])
    stiffness = (400.0, 250.0, 15.0)
    K_x = np.diag(stiffness)
    c = optimize_posture(model, q0, stiffness, objective=objective, samples=601)
    x0 = model.task_pose(q0)

    def objective_at(phi):
        target = x0.copy()
        target[2] = phi
        q = q0.copy()
        try:
            for value in np.linspace(x0[2], phi, 60):  # continuation keeps to the branch through q0
                target[2] = value
                q = solve_task_pose(model, target, q)
        except DicError:
            return 1e9  # out of reach along the self-motion
        if np.linalg.cond(model.task_jacobian(q)) > MAX_CONDITION:
            return 1e9
        return posture_objectives(model, q, K_x)[objective]

    scan = np.linspace(x0[2] - 3.0, x0[2] + 3.0, 61)  # optimize_posture's default span, 0.1 rad apart
    best = scan[int(np.argmin([objective_at(phi) for phi in scan]))]
    ref = minimize_scalar(objective_at, bounds=(best - 0.1, best + 0.1), method="bounded", options={"xatol": 1e-6})
    found = c.pd_error_after if objective == "pd-error" else c.coupling_after
    assert abs(c.extra_after - c.extra_before) > 0.05  # the optimum is not the start posture
    assert found == pytest.approx(ref.fun, rel=2e-3)
    assert c.extra_after == pytest.approx(ref.x, abs=0.02)
    np.testing.assert_allclose(model.task_pose(c.q_after)[:2], x0[:2], atol=1e-9)
    assert c.extra_after == pytest.approx(model.task_pose(c.q_after)[2], abs=1e-9)


def test_newton_reaches_a_task_pose():
    """solve_task_pose lands on the requested (x, z, phi)."""
    model = ArmModel(get_robot("planar3r"))
    target = model.task_pose(np.array([0.3, -1.0, 0.9]))
    q = solve_task_pose(model, target, np.array([0.5, -1.2, 0.6]))
    np.testing.assert_allclose(model.task_pose(q), target, atol=1e-10)


def test_an_arm_without_redundancy_is_refused():
    """planar2r has no free coordinate: the error says which robots have one."""
    model = ArmModel(get_robot("planar2r"))
    with pytest.raises(ConfigError, match="planar3r"):
        optimize_posture(model, np.array([0.5, -1.3]), (400.0, 250.0))
