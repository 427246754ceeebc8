"""Gain rows from the desired impedance and the posture, and when they apply."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coupler.impedance import joint_impedance
from dic_common.arm_model import ArmModel
from dic_common.config import SystemConfig
from dic_common.wire import GainRow


@dataclass(frozen=True)
class Desired:
    """What the user asked for: diagonal K_x, B_x in task order, equilibrium, decoupler."""

    stiffness: tuple[float, ...]
    damping: tuple[float, ...]
    q_d: tuple[float, ...]
    decoupler: bool

    @classmethod
    def from_config(cls, cfg: SystemConfig) -> Desired:
        return cls(cfg.stiffness, cfg.damping, cfg.q0, cfg.decoupler)


def gain_rows(model: ArmModel, desired: Desired, q: np.ndarray, version: int, k_apply: int,
              dt: float) -> list[GainRow]:
    """Split Z_theta = J(q)^T Z_c J(q) into one row per agent (eqs. 5, 8).

    Args:
        model: Pinocchio model of the arm.
        desired: Desired impedance and equilibrium.
        q: Scheduling posture [rad], shape (n,).
        version: Version number of this distribution.
        k_apply: First control step at which the rows apply.
        dt: Control period [s], for the rows' t_apply.
    """
    J = model.task_jacobian(np.asarray(q, dtype=float))
    K_theta, B_theta = joint_impedance(J, np.diag(desired.stiffness), np.diag(desired.damping))
    return [
        GainRow(version, k_apply, k_apply * dt, i, tuple(K_theta[i].tolist()), tuple(B_theta[i].tolist()),
                tuple(desired.q_d), desired.decoupler)
        for i in range(model.n)
    ]


def schedule_lead_steps(cfg: SystemConfig) -> int:
    """Steps between the posture sample a row is computed from and the step it applies.

    Half a schedule period, rounded down to whole decoupler periods (angles are
    only published every decoupler period), and at least one decoupler period.
    """
    R, S = cfg.decoupler_period_steps, cfg.schedule_period_steps
    return max(R, (S // 2) // R * R)


def basis_step(cfg: SystemConfig, k_apply: int) -> int:
    """The step whose posture the row applying at ``k_apply`` (a multiple of S, > 0) uses."""
    return k_apply - schedule_lead_steps(cfg)
