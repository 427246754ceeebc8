"""Resolve a configuration: robot defaults, then user values, then derived damping."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from coupler.impedance import cartesian_inertia, critical_damping
from dicontrol.common.errors import ConfigError, DicError
from dicontrol.config.system_config import SystemConfig, check_impedance
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot


def default_damping(
    robot: str,
    stiffness: tuple[float, ...],
    q0: tuple[float, ...],
    ratio: float | None = None,
    inertia: tuple[float, ...] | None = None,
) -> tuple[float, ...]:
    """Damping per task axis for damping ratio ``ratio`` (default: the arm's, RobotSpec.damping_ratio) given the
    task inertia at q0 (the arm's plus M_x)."""
    spec = get_robot(robot)
    if ratio is None:
        ratio = spec.damping_ratio
    model = ArmModel(spec)
    q = np.array(q0, dtype=float)
    J = model.task_jacobian(q)
    if np.linalg.matrix_rank(J) < J.shape[0]:
        raise ConfigError(f"q0 {list(q0)} is a singular posture of {robot}: choose another")
    lam = cartesian_inertia(J, model.mass_matrix(q))
    if inertia is not None:
        lam = lam + np.diag(inertia)
    return tuple(float(b) for b in critical_damping(np.array(stiffness), lam, ratio))


def resolve_config(
    robot: str,
    stiffness: tuple[float, ...] | None = None,
    damping: tuple[float, ...] | None = None,
    q0: tuple[float, ...] | None = None,
    **overrides: Any,
) -> SystemConfig:
    """Build a SystemConfig; missing stiffness/q0 come from the robot, damping near critical."""
    spec = get_robot(robot)
    q0 = tuple(spec.q0) if q0 is None else tuple(q0)
    stiffness = tuple(spec.stiffness) if stiffness is None else tuple(stiffness)
    if damping is None:  # from values checked first (lengths, signs), then every field by SystemConfig
        check_impedance(robot, stiffness, q0, overrides.get("inertia"))
        damping = default_damping(robot, stiffness, q0, inertia=overrides.get("inertia"))
    cfg = SystemConfig(robot=robot, stiffness=stiffness, damping=tuple(damping), q0=q0, **overrides)
    check_path_reachable(cfg)
    warn_if_shaping_is_risky(cfg)
    if cfg.estimate_rate_note is not None:
        logging.getLogger("dic.config").warning("%s", cfg.estimate_rate_note)
    return cfg


# Largest added-to-own joint inertia measured stable with the 20 ms acceleration filter (docs/theory.md).
MAX_STABLE_INERTIA_RATIO = 7.0


def warn_if_shaping_is_risky(cfg: SystemConfig) -> float:
    """Log a warning if inertia shaping asks a joint for more than it was measured to bear; return the ratio.

    The ratio is max_i M_theta,ii / D_theta,ii at q0: added joint inertia over the joint's own (with rotor).
    """
    if cfg.inertia is None or not any(cfg.inertia):
        return 0.0
    from orchestrator.gain_schedule import Desired, added_joint_inertia

    model = ArmModel(get_robot(cfg.robot))
    q0 = np.array(cfg.q0)
    ratio = float(
        np.max(np.diag(added_joint_inertia(model, Desired.from_config(cfg), q0)) / np.diag(model.mass_matrix(q0)))
    )
    if ratio > MAX_STABLE_INERTIA_RATIO:
        logging.getLogger("dic.config").warning(
            "inertia shaping asks a joint for %.1f times its own inertia; above %.0f it was measured unstable "
            "with a %.0f ms acceleration filter (docs/theory.md)",
            ratio,
            MAX_STABLE_INERTIA_RATIO,
            1e3 * cfg.acceleration_filter_s,
        )
    return ratio


def check_path_reachable(cfg: SystemConfig, samples: int = 50) -> None:
    """Refuse a path whose equilibrium leaves the workspace or crosses a singularity."""
    from orchestrator.gain_schedule import Desired, equilibrium_at

    path = cfg.path_spec
    if path is None:
        return
    model = ArmModel(get_robot(cfg.robot))
    desired = Desired.from_config(cfg)
    for t in np.linspace(path.start_s, path.start_s + path.period_s, samples):
        try:
            q = equilibrium_at(model, desired, float(t))
        except (DicError, np.linalg.LinAlgError):
            raise ConfigError(
                f"the {path.shape} of {path.amplitude_m:g} m leaves the workspace of {cfg.robot} "
                f"at t = {t:.2f} s; choose a smaller --amplitude or another --q0"
            ) from None
        if np.linalg.matrix_rank(model.task_jacobian(q)) < len(q):
            raise ConfigError(
                f"the {path.shape} of {path.amplitude_m:g} m reaches a singular posture of {cfg.robot} at t = {t:.2f} s"
            )
