"""Delay-margin theory: the general lifted model against the one-joint closed form and the drive split's model."""

import numpy as np
import pytest

from coupler.delay_margin import LinearArm, Loop, single_joint_radius
from coupler.loop_stability import growth_rate_per_s, spectral_radius

MASS, K, B, T = 0.05, 400.0, 4.0, 1e-3


@pytest.mark.parametrize("link", ["cmd_delay", "sense_delay"])
def test_general_model_equals_the_closed_form_of_one_joint(link):
    """A mass under PD with an ideal actuator and no torque loop: same spectral radius for d = 0..12 steps,
    and the same first unstable delay (8 steps here)."""
    arm = LinearArm(np.array([[MASS]]), np.zeros((1, 1)), np.zeros(1), 0.0)
    radii = []
    for d in range(13):
        loop = Loop(
            np.array([[K]]),
            np.array([[B]]),
            True,
            T,
            1,
            torque_kp=0.0,
            torque_ki_per_s=0.0,
            gravity_compensation=False,
            **{link: d},
        )
        general = spectral_radius(arm, loop)
        assert general == pytest.approx(single_joint_radius(MASS, K, B, T, d), rel=1e-9)
        radii.append(general)
    assert next(d for d, r in enumerate(radii) if r >= 1) == 8


def test_closed_form_agrees_with_the_continuous_time_margin():
    """For a small period the discrete onset approaches the continuous delay margin
    (tau = [pi/2 + atan(B w / K) - atan(m w / b)] / w at the crossover; b = 0 here)."""
    T_small = 1e-4
    w = np.sqrt((B**2 + np.sqrt(B**4 + 4 * MASS**2 * K**2)) / (2 * MASS**2))  # K^2 + B^2 w^2 = m^2 w^4
    tau = (np.arctan(B * w / K) + np.pi / 2 - np.pi / 2) / w  # atan(m w / 0) = pi/2
    onset = next(d for d in range(400) if single_joint_radius(MASS, K, B, T_small, d) >= 1)
    # The ZOH adds half a period of delay; the rest is the continuous margin.
    assert onset * T_small + T_small / 2 == pytest.approx(tau, rel=0.03)


def test_growth_rate_sign_is_the_stability():
    """The growth rate is negative for a stable loop and positive for one that a longer command delay destabilizes."""
    arm = LinearArm(np.array([[MASS]]), np.zeros((1, 1)), np.zeros(1), 0.0)
    stable = Loop(np.array([[K]]), np.array([[B]]), True, T, 1, torque_kp=0, torque_ki_per_s=0, cmd_delay=2)
    unstable = Loop(np.array([[K]]), np.array([[B]]), True, T, 1, torque_kp=0, torque_ki_per_s=0, cmd_delay=10)
    assert growth_rate_per_s(arm, stable) < 0 < growth_rate_per_s(arm, unstable)


def test_the_drive_split_without_cross_terms_is_the_agent_split_with_its_loop_undelayed():
    """No decoupler, no gravity compensation: both splits are each joint's PD and torque loop on fresh sensing,
    so their radii agree; with the cross terms the drive split's feed-forward, a period later, changes it."""
    from dicontrol.experiments.delay_margin import linear_arm
    from orchestrator.resolve import resolve_config

    cfg = resolve_config("planar3r")
    arm = linear_arm(cfg)
    Kj = np.array([[300.0, 40.0, 5.0], [40.0, 120.0, 8.0], [5.0, 8.0, 20.0]])
    Bj = 0.05 * Kj
    for R in (1, 10):
        plain = dict(dt=1e-3, decoupler_period=R, physics_substeps=2, gravity_compensation=False)
        agent = spectral_radius(arm, Loop(Kj, Bj, False, **plain))
        drive = spectral_radius(
            arm, Loop(Kj, Bj, False, pd_loop="drive", angle_delay=7, sense_delay=3, cmd_delay=12, **plain)
        )  # the links carry nothing that acts
        assert drive == pytest.approx(agent, rel=1e-9)
    coupled = dict(dt=1e-3, decoupler_period=10, physics_substeps=2)
    assert spectral_radius(arm, Loop(Kj, Bj, True, pd_loop="drive", **coupled)) != pytest.approx(
        spectral_radius(arm, Loop(Kj, Bj, True, **coupled)), rel=1e-6
    )


def test_the_drive_models_lead_is_a_period_by_default_and_a_shorter_one_is_another_loop():
    """drive_lead 0 (the default) and R are one loop; a lead of one step changes the radius."""
    from dicontrol.experiments.delay_margin import linear_arm
    from orchestrator.resolve import resolve_config

    arm = linear_arm(resolve_config("planar3r"))
    Kj = np.array([[300.0, 40.0, 5.0], [40.0, 120.0, 8.0], [5.0, 8.0, 20.0]])
    loop = dict(dt=1e-3, decoupler_period=10, physics_substeps=2, pd_loop="drive", angle_delay=20)
    default = spectral_radius(arm, Loop(Kj, 0.05 * Kj, True, **loop))
    assert spectral_radius(arm, Loop(Kj, 0.05 * Kj, True, drive_lead=10, **loop)) == default
    assert spectral_radius(arm, Loop(Kj, 0.05 * Kj, True, drive_lead=1, **loop)) != pytest.approx(default, rel=1e-6)
