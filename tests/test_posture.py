"""Posture search over the self-motion (section 2), on the real Pinocchio model."""

import numpy as np
import pytest

from dic_common.arm_model import ArmModel
from dic_common.errors import ConfigError
from dic_common.robots import get_robot
from orchestrator.posture import optimize_posture, solve_task_pose


def test_each_objective_improves_on_q0_and_the_end_effector_stays_put():
    """Both searches end no worse than q0 on their own objective, with x and z unchanged."""
    model = ArmModel(get_robot("planar3r"))
    q0 = np.array([0.5, -1.2, 0.6])
    for objective in ("pd-error", "coupling"):
        c = optimize_posture(model, q0, (400.0, 250.0, 15.0), objective=objective, samples=121)
        own_before, own_after = ((c.pd_error_before, c.pd_error_after) if objective == "pd-error"
                                 else (c.coupling_before, c.coupling_after))
        assert own_after <= own_before
        np.testing.assert_allclose(model.task_pose(c.q_after)[:2], model.task_pose(q0)[:2], atol=1e-9)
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
