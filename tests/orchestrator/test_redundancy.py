"""Holding a redundant arm's self-motion: the augmented task and the nullspace term."""

import numpy as np
import pytest

from coupler.impedance import joint_impedance, pd_only_cartesian_stiffness, tip_stiffness
from coupler.redundancy import nullspace_impedance, nullspace_projector
from dicontrol.common.errors import ConfigError
from dicontrol.config.system_config import SystemConfig
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot
from orchestrator.gain_schedule import Desired, joint_gains
from orchestrator.resolve import resolve_config


def _pose_jacobian(robot):
    model = ArmModel(get_robot(robot))
    q0 = np.array(model.spec.q0)
    keep = [i for i, c in enumerate(model.spec.task) if c != model.spec.extra]
    return model, q0, model.task_jacobian(q0), keep


def test_projector_is_symmetric_idempotent_and_kills_the_task():
    """The nullspace projector is symmetric and idempotent, removes every task motion, and keeps the one self-motion."""
    _, _, J, keep = _pose_jacobian("panda")
    N = nullspace_projector(J[keep])
    np.testing.assert_allclose(N, N.T, atol=1e-12)
    np.testing.assert_allclose(N @ N, N, atol=1e-12)
    np.testing.assert_allclose(J[keep] @ N, 0.0, atol=1e-12)
    assert np.linalg.matrix_rank(N, tol=1e-9) == 1  # 7 joints, 6 task coordinates


@pytest.mark.parametrize("robot", ["grla", "panda"])
def test_both_ways_give_the_tip_exactly_K_x_but_different_diagonals(robot):
    """A tip wrench sees K_x with either hold; the PD loops' diagonal (all they apply alone) differs."""
    model, q0, J, keep = _pose_jacobian(robot)
    k = np.array(model.spec.stiffness)
    K_aug, _ = joint_impedance(J, np.diag(k), np.diag(k))
    free = [i for i in range(len(k)) if i not in keep][0]
    K_ns, B_ns = nullspace_impedance(J[keep], np.diag(k[keep]), np.diag(k[keep]), k[free], 2.0)
    np.testing.assert_allclose(tip_stiffness(J[keep], K_aug), np.diag(k[keep]), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(tip_stiffness(J[keep], K_ns), np.diag(k[keep]), rtol=1e-9, atol=1e-9)
    assert np.all(np.linalg.eigvalsh(K_ns) > 0) and np.all(np.linalg.eigvalsh(B_ns) > 0)
    # The two differ by the hold term alone, k (e e^T - N): so do the diagonals the PD loops apply.
    e = np.eye(len(q0))[int(model.spec.extra[1:])]
    np.testing.assert_allclose(K_aug - K_ns, k[free] * (np.outer(e, e) - nullspace_projector(J[keep])), atol=1e-8)
    assert not np.allclose(np.diag(K_aug), np.diag(K_ns))


def test_pd_only_stiffness_of_a_square_jacobian_is_the_papers_formula():
    """The PD loops' tip stiffness for a square Jacobian is the paper's J^-T diag(K_theta) J^-1."""
    model, q0, J, _ = _pose_jacobian("planar3r")
    K_theta, _ = joint_impedance(J, np.diag(model.spec.stiffness), np.diag(model.spec.stiffness))
    J_inv = np.linalg.inv(J)
    np.testing.assert_allclose(
        pd_only_cartesian_stiffness(J, K_theta), J_inv.T @ np.diag(np.diag(K_theta)) @ J_inv, rtol=1e-10
    )


def test_the_schedule_uses_the_configured_hold():
    """joint_gains follows SystemConfig.redundancy; nullspace is refused where there is no redundancy."""
    cfg = resolve_config("panda", redundancy="nullspace")
    model = ArmModel(get_robot("panda"))
    q0 = np.array(cfg.q0)
    K_theta, _ = joint_gains(model, Desired.from_config(cfg), q0)
    keep = list(cfg.controlled_task)
    assert len(keep) == 6
    np.testing.assert_allclose(
        tip_stiffness(model.task_jacobian(q0)[keep], K_theta),
        np.diag(np.array(cfg.stiffness)[keep]),
        rtol=1e-9,
        atol=1e-9,
    )
    with pytest.raises(ConfigError, match="needs a redundant arm"):
        SystemConfig(robot="planar2r", stiffness=(1.0, 1.0), damping=(1.0, 1.0), q0=(0.5, -1.3), redundancy="nullspace")
    with pytest.raises(ConfigError, match="valid: augmented, nullspace"):
        SystemConfig(robot="panda", stiffness=cfg.stiffness, damping=cfg.damping, q0=cfg.q0, redundancy="pinv")


def test_eq41_under_the_nullspace_hold_keeps_the_self_motion_spring():
    """The corrected equilibrium moves the task by dx and keeps q_d's self-motion offset for k_n N."""
    from orchestrator.gain_schedule import corrected_equilibrium

    model, q0, J, keep = _pose_jacobian("grla")
    q = q0 + np.array([0.02, -0.03, 0.1, 0.05])
    q_new = corrected_equilibrium(model, q0, q, tuple(keep))
    J_q = model.task_jacobian(q)[keep]
    N = nullspace_projector(J_q)
    np.testing.assert_allclose(N @ (q_new - q), N @ (q0 - q), atol=1e-12)
    np.testing.assert_allclose(J_q @ (q_new - q), model.task_error(model.task_pose(q0), q)[keep], atol=1e-12)
    assert np.linalg.norm(N @ (q0 - q)) > 1e-3  # the case matters: there is a self-motion offset


def test_gain_rows_carry_the_added_inertia_of_eq18():
    """Each row's inertia_row is row i of J^T M_x J; zero rows without inertia shaping."""
    from orchestrator.gain_schedule import gain_rows

    cfg = resolve_config("panda", inertia=(2.0, 2.0, 2.0, 0.01, 0.01, 0.01, 0.05))
    model = ArmModel(get_robot("panda"))
    q0 = np.array(cfg.q0)
    rows = gain_rows(model, Desired.from_config(cfg), q0, 1, 0, cfg.dt)
    J = model.task_jacobian(q0)
    np.testing.assert_allclose(np.array([r.inertia_row for r in rows]), J.T @ np.diag(cfg.inertia) @ J, atol=1e-12)
    plain = gain_rows(model, Desired.from_config(resolve_config("panda")), q0, 1, 0, cfg.dt)
    assert all(not any(r.inertia_row) for r in plain)
