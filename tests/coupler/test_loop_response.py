"""The linear loop driven by a joint torque step: its input map and its steady state, by closed forms."""

import numpy as np
import pytest

from coupler.delay_margin import LinearArm, Loop, plant_step
from coupler.loop_response import torque_input, torque_step_response

M = np.array([[0.30, 0.05], [0.05, 0.10]])
G = np.array([[-2.0, -0.5], [-0.5, -1.0]])
K = np.array([[60.0, 12.0], [12.0, 25.0]])
B = np.array([[3.0, 0.6], [0.6, 1.5]])


def test_a_torque_enters_as_a_held_command_does_with_an_ideal_actuator():
    """Without actuator lag, a joint torque held over a period moves q and dq as the same held command does."""
    arm = LinearArm(M, G, np.array([0.1, 0.1]), 0.0)
    loop = Loop(K, B, True, 1e-3, 10)
    _, Bp, _ = plant_step(arm, loop)
    assert np.allclose(torque_input(arm, loop)[:4], Bp[:4], rtol=1e-12, atol=1e-15)


def test_the_substep_input_is_the_limit_of_the_exact_one():
    """MuJoCo's substeps (semi-implicit Euler) and the exact discretization agree as the substeps shrink."""
    arm = LinearArm(M, G, np.array([0.1, 0.1]), 0.002)
    exact = torque_input(arm, Loop(K, B, True, 1e-3, 10))
    fine = torque_input(arm, Loop(K, B, True, 1e-3, 10, physics_substeps=200))
    assert np.allclose(fine[:4], exact[:4], rtol=2e-2, atol=1e-9)


@pytest.mark.parametrize(("pd_loop", "delay"), [("agent", 0), ("agent", 15), ("drive", 0), ("drive", 15)])
def test_the_step_settles_at_the_joint_stiffness_displacement(pd_loop, delay):
    """With gravity compensated, the loop with its decoupler rests at q = K_theta^-1 tau, whatever the split and
    the angle links' delay (both splits' maps, driven; 3 s of 1 kHz steps)."""
    arm = LinearArm(M, G, np.array([0.1, 0.1]), 0.002)
    loop = Loop(K, B, True, 1e-3, 10, angle_delay=delay, physics_substeps=2, pd_loop=pd_loop)
    tau = np.array([0.6, -0.2])
    q = torque_step_response(arm, loop, tau, 3000, first_phase=3)
    assert np.allclose(q[-1], np.linalg.solve(K, tau), rtol=1e-3)
    assert np.all(q[0] == 0) and np.abs(q[1]).max() > 0
