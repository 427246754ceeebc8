"""Pure math of the coupling: properties, not hard-coded numbers."""

import numpy as np
import pytest

from coupler.impedance import cartesian_inertia, critical_damping, joint_impedance, pd_only_cartesian_stiffness
from coupler.stiffness_fit import fit_stiffness, relative_error, scaled_compliance_error
from coupler.task_space import TaskSpace, quat_to_phi, task_to_wrench, wrench_to_task

rng = np.random.default_rng(1)


def test_joint_impedance_maps_back_to_the_cartesian_impedance():
    """J^-T (J^T K J) J^-1 = K for a square J, and Z_theta is symmetric."""
    J = rng.normal(size=(3, 3))
    K = np.diag([400.0, 250.0, 15.0])
    B = np.diag([40.0, 30.0, 2.0])
    K_t, B_t = joint_impedance(J, K, B)
    np.testing.assert_allclose(K_t, K_t.T)
    np.testing.assert_allclose(B_t, B_t.T)
    Ji = np.linalg.inv(J)
    np.testing.assert_allclose(Ji.T @ K_t @ Ji, K, atol=1e-9)


def test_pd_only_stiffness_equals_desired_only_when_z_theta_is_diagonal():
    """Without the off-diagonal terms the tip stiffness is wrong unless J makes Z_theta diagonal."""
    K = np.diag([400.0, 250.0])
    J_diag = np.diag([0.7, 0.4])
    K_t, _ = joint_impedance(J_diag, K, K)
    np.testing.assert_allclose(pd_only_cartesian_stiffness(J_diag, K_t), K)
    J = np.array([[0.5, 0.2], [0.3, 0.6]])
    K_t, _ = joint_impedance(J, K, K)
    assert relative_error(pd_only_cartesian_stiffness(J, K_t), K) > 0.1


def test_cartesian_inertia_square_case_is_eq21():
    """(J D^-1 J^T)^-1 equals J^-T D J^-1 when J is square."""
    J = rng.normal(size=(3, 3))
    A = rng.normal(size=(3, 3))
    D = A @ A.T + 3 * np.eye(3)
    Ji = np.linalg.inv(J)
    np.testing.assert_allclose(cartesian_inertia(J, D), Ji.T @ D @ Ji, rtol=1e-9)


def test_critical_damping_gives_unit_damping_ratio():
    """b = 2 sqrt(k m) gives zeta = b / (2 sqrt(k m)) = 1 per axis."""
    k = np.array([400.0, 100.0])
    lam = np.diag([2.0, 0.5])
    b = critical_damping(k, lam)
    np.testing.assert_allclose(b / (2 * np.sqrt(k * np.diag(lam))), 1.0)


@pytest.mark.parametrize("intercept", [False, True])
def test_fit_stiffness_recovers_a_known_matrix(intercept):
    """Noise-free samples of F = K dx (+ offset) give back K exactly."""
    K = np.array([[400.0, 30.0], [30.0, 250.0]])
    D = rng.normal(scale=1e-3, size=(10, 2))
    offset = np.array([0.2, -0.1]) if intercept else np.zeros(2)
    F = D @ K.T + offset
    np.testing.assert_allclose(fit_stiffness(D, F, intercept=intercept), K, rtol=1e-9)


def test_fit_stiffness_rejects_mismatched_shapes():
    """Shapes are checked, with both shapes in the message."""
    with pytest.raises(ValueError, match="must both be"):
        fit_stiffness(np.zeros((4, 2)), np.zeros((4, 3)))


def test_phi_of_a_rotation_about_y():
    """quat_to_phi inverts a rotation about y by phi, across the range."""
    for phi in np.linspace(-3.0, 3.0, 13):
        quat = np.array([np.cos(phi / 2), 0.0, np.sin(phi / 2), 0.0])
        assert quat_to_phi(quat) == pytest.approx(phi, abs=1e-12)
    pos = np.array([0.1, 0.2, 0.3])
    identity = np.array([1.0, 0, 0, 0])
    values = TaskSpace(("x", "z", "phi")).values_from_quat(pos, identity, np.zeros(3))
    np.testing.assert_allclose(values, [0.1, 0.3, 0.0])


def test_task_wrench_round_trip():
    """Task forces go to the right wrench slots (phi is the torque about y) and back."""
    w = task_to_wrench(("x", "z", "phi"), np.array([1.0, 2.0, 3.0]))
    np.testing.assert_array_equal(w, [1.0, 0.0, 2.0, 0.0, 3.0, 0.0])
    np.testing.assert_array_equal(wrench_to_task(("x", "z", "phi"), w), [1.0, 2.0, 3.0])


def test_scaled_compliance_error_weighs_translation_and_rotation_alike():
    """A 10 % compliance error on a stiff translation counts as much as on a soft rotation."""
    K_ref = np.diag([800.0, 40.0])
    off_translation = np.diag([800.0 / 1.1, 40.0])
    off_rotation = np.diag([800.0, 40.0 / 1.1])
    e_t = scaled_compliance_error(off_translation, K_ref, K_ref)
    e_r = scaled_compliance_error(off_rotation, K_ref, K_ref)
    assert e_t == pytest.approx(e_r) and e_t == pytest.approx(0.1 / np.sqrt(2))
    # Unscaled, the translation error would almost vanish beside the rotation's compliance.
    assert relative_error(np.linalg.inv(off_translation), np.linalg.inv(K_ref)) < 0.01
