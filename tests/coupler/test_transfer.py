"""Closed forms of the paper tied to the numerical transfer function J A(s)^-1 J^T."""

import numpy as np
import pytest

from coupler.impedance import joint_impedance
from coupler.linearization import effective_stiffness, incremental_equilibrium, linearization_error
from coupler.transfer import cartesian_compliance, impedance_model_compliance, parameter_count
from coupler.two_joint import two_joint_coefficients, two_joint_compliance, two_joint_final_values

J2 = np.array([[-0.62, -0.31], [0.45, -0.28]])
I1, I2 = 0.35, 0.08
KX, KY, BX, BY = 400.0, 250.0, 40.0, 25.0
S_POINTS = [0.3j, 2.0 + 5j, 17j, -1.0 + 40j, 3.0]


@pytest.mark.parametrize("s", S_POINTS)
def test_two_joint_closed_form_matches_numerical_transfer(s):
    """Eqs. 31-35 equal J A(s)^-1 J^T with the decoupler, at several points of the s-plane."""
    K_t, B_t = joint_impedance(J2, np.diag([KX, KY]), np.diag([BX, BY]))
    numeric = cartesian_compliance(s, J2, np.diag([I1, I2]), K_t, B_t, decoupler=True)
    closed = two_joint_compliance(s, two_joint_coefficients(J2, I1, I2), KX, KY, BX, BY)
    np.testing.assert_allclose(closed, numeric, rtol=1e-10)


def test_final_values_and_the_pd_only_steady_state():
    """At s -> 0 the decoupled arm has compliance diag(1/Kx, 1/Ky) (eqs. 36-37); PD-only does not."""
    K_t, B_t = joint_impedance(J2, np.diag([KX, KY]), np.diag([BX, BY]))
    D = np.diag([I1, I2])
    np.testing.assert_allclose(
        cartesian_compliance(1e-9, J2, D, K_t, B_t, True).real, two_joint_final_values(KX, KY), rtol=1e-6, atol=1e-12
    )
    pd_only = cartesian_compliance(1e-9, J2, D, K_t, B_t, False).real
    assert abs(pd_only[0, 1]) > 1e-4


@pytest.mark.parametrize("s", S_POINTS)
def test_eq24_is_the_decoupled_system_for_any_joint_count(s):
    """For a square J and zero added mass, eq. 24 equals J A^-1 J^T (3 joints, full inertia)."""
    rng = np.random.default_rng(3)
    J = rng.normal(size=(3, 3))
    R = rng.normal(size=(3, 3))
    D = R @ R.T + np.eye(3)
    K, B = np.diag([400.0, 250.0, 15.0]), np.diag([40.0, 25.0, 2.0])
    K_t, B_t = joint_impedance(J, K, B)
    np.testing.assert_allclose(
        impedance_model_compliance(s, J, D, np.zeros((3, 3)), B, K),
        cartesian_compliance(s, J, D, K_t, B_t, True),
        rtol=1e-9,
        atol=1e-14,
    )


def test_parameter_count_is_the_symmetric_entries():
    """Eq. 6 gives 28 for 7 joints (the paper's number) and N (N+1)/2 in general."""
    assert parameter_count(7) == 28
    assert [parameter_count(n) for n in range(1, 8)] == [n * (n + 1) // 2 for n in range(1, 8)]


def test_linearization_error_and_the_incremental_update():
    """Eq. 38/39 are exact when dx_true = J dtheta, and eq. 41 lands on theta + J^-1 dx."""
    dtheta = np.array([0.01, -0.03])
    dx = J2 @ dtheta
    np.testing.assert_allclose(linearization_error(J2, dtheta, dx), 0.0, atol=1e-15)
    np.testing.assert_allclose(effective_stiffness(np.array([KX, KY]), J2, dtheta, dx * 1.1), np.array([KX, KY]) / 1.1)
    theta = np.array([0.5, -1.3])
    np.testing.assert_allclose(J2 @ (incremental_equilibrium(theta, J2, dx) - theta), dx, atol=1e-15)


def test_model_step_response_settles_at_k_inverse_f_and_matches_a_1dof_closed_form():
    """x(inf) = K^-1 F; a critically damped 1-DOF case follows (1 - (1 + w t) e^-wt) F / k."""
    from coupler.step_response import model_step_response

    M, K = np.array([[2.0]]), np.array([[200.0]])
    w = np.sqrt(200.0 / 2.0)
    B = np.array([[2 * np.sqrt(200.0 * 2.0)]])
    t = np.linspace(0, 1.0, 11)
    x = model_step_response(M, B, K, np.array([3.0]), t)[:, 0]
    np.testing.assert_allclose(x, 3.0 / 200.0 * (1 - (1 + w * t) * np.exp(-w * t)), atol=1e-12)
    rng = np.random.default_rng(4)
    R = rng.normal(size=(3, 3))
    M3 = R @ R.T + np.eye(3)
    K3, B3 = np.diag([400.0, 250.0, 15.0]), np.diag([80.0, 60.0, 5.0])
    f = np.array([1.0, -0.5, 0.02])
    np.testing.assert_allclose(
        model_step_response(M3, B3, K3, f, np.array([60.0]))[0], np.linalg.solve(K3, f), rtol=1e-6
    )


def test_the_step_response_at_even_times_is_the_exponential_at_each_time():
    """At evenly spaced times the response propagated sample to sample equals expm at every time (to 1e-12 of
    its size), and uneven times still take the exact exponential of each."""
    import numpy as np

    from coupler.step_response import model_step_response

    M, B, K = np.diag([0.5, 0.3]), np.array([[20.0, 1.0], [1.0, 12.0]]), np.diag([400.0, 250.0])
    force = np.array([4.0, -1.0])
    even = np.arange(2001) * 1e-3
    each = np.array([model_step_response(M, B, K, force, np.array([t]))[0] for t in even])
    assert np.abs(model_step_response(M, B, K, force, even) - each).max() <= 1e-12 * np.abs(each).max()
    uneven = np.array([0.0, 0.01, 0.5, 2.0])
    assert np.allclose(model_step_response(M, B, K, force, uneven)[-1], np.linalg.solve(K, force), rtol=1e-6)
