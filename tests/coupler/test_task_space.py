"""Task coordinates: values, Jacobian rows and wrench slots agree with each other."""

import numpy as np
import pytest

from coupler.task_space import TaskSpace, validate_task
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import ROBOTS, get_robot


@pytest.mark.parametrize("name", sorted(ROBOTS))
def test_task_jacobian_is_the_derivative_of_the_task_values(name):
    """At the home posture (R = R_ref) a central difference of task_pose matches task_jacobian."""
    model = ArmModel(get_robot(name))
    q0 = np.array(model.spec.q0)
    J = model.task_jacobian(q0)
    h = 1e-6
    J_fd = np.column_stack(
        [
            model.task_space.difference(model.task_pose(q0 + h * e), model.task_pose(q0 - h * e)) / (2 * h)
            for e in np.eye(len(q0))
        ]
    )
    np.testing.assert_allclose(J, J_fd, atol=1e-7)
    assert np.linalg.matrix_rank(J) == len(q0)


def test_rotation_coordinates_are_the_rotation_vector_from_the_reference():
    """rx, ry, rz of R = Rot(axis, a) R_ref are a * axis, whatever R_ref is."""
    rng = np.random.default_rng(3)
    from scipy.spatial.transform import Rotation

    R_ref = Rotation.from_rotvec(rng.normal(size=3)).as_matrix()
    ts = TaskSpace(("x", "rx", "ry", "rz"), R_ref)
    rotvec = np.array([0.3, -0.2, 0.5])
    R = Rotation.from_rotvec(rotvec).as_matrix() @ R_ref
    np.testing.assert_allclose(ts.values(np.array([0.7, 0, 0]), R, np.zeros(2)), [0.7, *rotvec], atol=1e-12)


def test_joint_coordinates_read_the_posture_and_take_no_wrench():
    """q<i> is joint i's angle, a unit Jacobian row, and no end-effector wrench can load it."""
    ts = TaskSpace(("x", "z", "q1"))
    assert ts.values(np.array([1.0, 2.0, 3.0]), np.eye(3), np.array([0.1, 0.2])).tolist() == [1.0, 3.0, 0.2]
    np.testing.assert_array_equal(ts.jacobian(np.arange(12.0).reshape(6, 2))[2], [0.0, 1.0])
    assert ts.loadable == (0, 1)
    np.testing.assert_array_equal(ts.to_wrench(np.array([1.0, 2.0, 0.0])), [1, 0, 2, 0, 0, 0])
    with pytest.raises(ValueError, match="joint angle"):
        ts.to_wrench(np.array([1.0, 2.0, 3.0]))


@pytest.mark.parametrize(
    "task, n, message",
    [
        (("x", "x"), 2, "repeat"),
        (("x", "w"), 2, "unknown task coordinate 'w'"),
        (("x", "q5"), 2, "out of range"),
        (("phi", "ry"), 2, "two views"),
    ],
)
def test_invalid_tasks_are_refused_with_the_reason(task, n, message):
    """A task with a repeated, unknown or out-of-range coordinate, or two views of one rotation, is refused."""
    with pytest.raises(ValueError, match=message):
        validate_task(task, n)


def test_phi_differences_wrap():
    """phi differences are taken the short way round."""
    ts = TaskSpace(("x", "phi"))
    np.testing.assert_allclose(ts.difference(np.array([0.0, 3.1]), np.array([0.0, -3.1])), [0.0, 6.2 - 2 * np.pi])


def test_newton_error_is_the_geodesic_away_from_home():
    """Away from R_ref the rotation error of task_error is what the w rows of J integrate to first order."""
    model = ArmModel(get_robot("panda"))
    q = np.array(model.spec.q0) + np.array([0.4, -0.3, 0.5, 0.3, -0.4, 0.3, 0.6])
    dq = 1e-6 * np.array([1.0, -2.0, 0.5, 1.5, -1.0, 2.0, 0.7])
    predicted = model.task_jacobian(q) @ dq
    np.testing.assert_allclose(model.task_error(model.task_pose(q + dq), q), predicted, atol=1e-11)
