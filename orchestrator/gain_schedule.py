"""Gain rows from the desired impedance and the posture, and when they apply."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coupler.impedance import joint_impedance
from coupler.linearization import incremental_equilibrium
from coupler.path import PathSpec
from coupler.redundancy import nullspace_impedance, nullspace_projector
from dicontrol.config.system_config import SystemConfig
from dicontrol.model.arm_model import ArmModel
from dicontrol.protocol.wire import GainRow
from orchestrator.posture import solve_task_pose


@dataclass(frozen=True)
class Desired:
    """What the user asked for: diagonal K_x, B_x in task order, equilibrium, decoupler.

    With ``correction`` the equilibrium handed to the agents is updated at every
    schedule from the measured posture by eq. 41, so that the joint spring
    produces K_x times the true Cartesian displacement, not its linearization.
    """

    stiffness: tuple[float, ...]
    damping: tuple[float, ...]
    q_d: tuple[float, ...]
    decoupler: bool
    correction: bool = False
    path: PathSpec | None = None
    controlled: tuple[int, ...] | None = None  # task indices under nullspace redundancy; None: all
    inertia: tuple[float, ...] | None = None  # diagonal added task inertia M_x; None: none

    @classmethod
    def from_config(cls, cfg: SystemConfig) -> Desired:
        controlled = cfg.controlled_task if cfg.redundancy == "nullspace" else None
        return cls(
            cfg.stiffness,
            cfg.damping,
            cfg.q0,
            cfg.decoupler,
            cfg.stiffness_correction,
            cfg.path_spec,
            controlled,
            cfg.inertia,
        )


def added_joint_inertia(model: ArmModel, desired: Desired, q: np.ndarray) -> np.ndarray:
    """M_theta = J^T M_x J [kg m^2], shape (n, n) (eq. 18), over the controlled task coordinates."""
    n = model.n
    if desired.inertia is None or not any(desired.inertia):
        return np.zeros((n, n))
    c = list(range(len(desired.inertia))) if desired.controlled is None else list(desired.controlled)
    J = model.task_jacobian(q)[c]
    return J.T @ np.diag(np.array(desired.inertia)[c]) @ J


def joint_gains(model: ArmModel, desired: Desired, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """K_theta [N m/rad] and B_theta [N m s/rad], shape (n, n), of the desired impedance at posture q [rad].

    J^T Z_c J over the whole (square) task, or, under nullspace redundancy, over the
    controlled coordinates plus the extra coordinate's gains on the self-motion.
    """
    J = model.task_jacobian(q)
    K, B = np.array(desired.stiffness), np.array(desired.damping)
    if desired.controlled is None:
        return joint_impedance(J, np.diag(K), np.diag(B))
    c = list(desired.controlled)
    (free,) = [i for i in range(len(K)) if i not in desired.controlled]
    return nullspace_impedance(J[c], np.diag(K[c]), np.diag(B[c]), float(K[free]), float(B[free]))


def equilibrium_at(model: ArmModel, desired: Desired, t: float) -> np.ndarray:
    """Joint equilibrium [rad] at time t [s]: q_d, or the posture reaching q_d's pose moved along the path.

    Raises DicError if the path leaves the workspace (resolve_config checks this before a run).
    """
    q_d = np.array(desired.q_d, dtype=float)
    if desired.path is None or t <= desired.path.start_s:
        return q_d
    target = model.task_pose(q_d)
    target[:2] += desired.path.offset(t)
    return solve_task_pose(model, target, q_d)


def corrected_equilibrium(
    model: ArmModel, q_d: np.ndarray, q: np.ndarray, controlled: tuple[int, ...] | None = None
) -> np.ndarray:
    """Eq. 41: theta_d,new = theta + J(theta)^-1 (x_d - x(theta)), x_d the task pose at q_d [rad].

    ``controlled`` restricts dx and J to those task coordinates (nullspace redundancy; J^-1 is then
    the pseudo-inverse, whose step has no self-motion component: the self-motion part of q_d - q is
    added back, so the nullspace spring k_n N still pulls towards q_d).
    """
    c = list(range(len(model.spec.task))) if controlled is None else list(controlled)
    J = model.task_jacobian(q)[c]
    q_new = incremental_equilibrium(q, J, model.task_error(model.task_pose(q_d), q)[c])
    if controlled is None:
        return q_new
    return q_new + nullspace_projector(J) @ (np.asarray(q_d) - np.asarray(q))


def gain_rows(
    model: ArmModel, desired: Desired, q: np.ndarray, version: int, k_apply: int, dt: float, set_count: int = 0
) -> list[GainRow]:
    """Split Z_theta = J(q)^T Z_c J(q) into one row per agent (eqs. 5, 8).

    Args:
        model: Pinocchio model of the arm.
        desired: Desired impedance and equilibrium.
        q: Scheduling posture [rad], shape (n,).
        version: Version number of this distribution.
        k_apply: First control step at which the rows apply.
        dt: Control period [s], for the rows' t_apply.
        set_count: ``dic set`` requests accepted so far (the agents smooth a change of it).
    """
    q = np.asarray(q, dtype=float)
    K_theta, B_theta = joint_gains(model, desired, q)
    M_theta = added_joint_inertia(model, desired, q)
    t_apply = k_apply * dt
    q_target = equilibrium_at(model, desired, t_apply)
    q_d = tuple(q_target.tolist())
    dq_d = tuple(0.0 for _ in q_d)
    if desired.path is not None and desired.path.feedforward:
        h = 1e-3  # [s]: central difference of the path's equilibrium
        dq_d = tuple(
            (
                (equilibrium_at(model, desired, t_apply + h) - equilibrium_at(model, desired, t_apply - h)) / (2 * h)
            ).tolist()
        )
    if desired.correction:
        q_d = tuple(corrected_equilibrium(model, q_target, q, desired.controlled).tolist())
    return [
        GainRow(
            version,
            k_apply,
            k_apply * dt,
            i,
            tuple(K_theta[i].tolist()),
            tuple(B_theta[i].tolist()),
            tuple(q_d),
            desired.decoupler,
            dq_d,
            tuple(M_theta[i].tolist()),
            set_count,
        )
        for i in range(model.n)
    ]


def basis_step(cfg: SystemConfig, k_apply: int) -> int:
    """The step whose posture the row applying at ``k_apply`` (a multiple of S, > 0) uses."""
    return k_apply - cfg.schedule_lead_steps
