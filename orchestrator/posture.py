"""`dic optimize-posture`: use redundancy to pick the posture with the least coupling (section 2).

The arm holds its end-effector position; the extra task coordinate (the one
added to make J square, e.g. phi on planar3r) is left free, and the
self-motion it spans is searched for the best posture by one of two objectives:

- ``coupling``: the paper's, K_theta = J^T K_x J closest to diagonal
  (coupler.redundancy.coupling_index);
- ``pd-error``: what the off-diagonal terms cost when the decoupler is off,
  ||J^-T diag(K_theta) J^-1 - K_x|| / ||K_x||, the PD-only stiffness error, on
  the coordinates a tip wrench loads (what static-stiffness measures: without
  a joint-angle extra coordinate, (J_L diag(K_theta)^-1 J_L^T)^-1 against K_x,LL).

They need not agree: the normalized off-diagonal size can fall while the
PD-only stiffness error grows (see the README).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from coupler.impedance import joint_impedance, pd_only_cartesian_stiffness
from coupler.redundancy import coupling_index
from coupler.stiffness_fit import relative_error
from coupler.task_space import rotation_to_phi, rotation_vector
from dicontrol.common.errors import ConfigError, DicError
from dicontrol.config.command_defaults import MAX_CONDITION
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.mujoco_model import model_facts
from joint_agent.drive import LIMIT_MARGIN

OBJECTIVES = ("pd-error", "coupling")


class PostureChoice(NamedTuple):
    """Before and after: postures [rad], both objectives [-], the extra coordinate's value."""

    q_before: np.ndarray
    q_after: np.ndarray
    extra_before: float
    extra_after: float
    coupling_before: float
    coupling_after: float
    pd_error_before: float
    pd_error_after: float


def posture_objectives(model: ArmModel, q: np.ndarray, K_x: np.ndarray) -> dict[str, float]:
    """Both objectives at posture q [rad] for the task stiffness K_x, shape (m, m)."""
    J = model.task_jacobian(q)
    K_theta = joint_impedance(J, K_x, K_x)[0]
    L = list(model.task_space.loadable)
    return {
        "coupling": coupling_index(K_theta),
        "pd-error": relative_error(pd_only_cartesian_stiffness(J[L], K_theta), K_x[np.ix_(L, L)]),
    }


def solve_task_pose(
    model: ArmModel, target: np.ndarray, q_guess: np.ndarray, tol: float = 1e-12, max_iter: int = 50
) -> np.ndarray:
    """Newton's method on the square task Jacobian: q with task_pose(q) = target."""
    q = np.array(q_guess, dtype=float)
    for _ in range(max_iter):
        err = model.task_error(target, q)
        if np.linalg.norm(err) < tol:
            return q
        q = q + np.linalg.solve(model.task_jacobian(q), err)
    raise DicError(f"no posture reaches the task pose {target.tolist()} from {q_guess.tolist()}")


def within_limits(q: np.ndarray, limits: tuple[tuple[float, float] | None, ...], margin: float = LIMIT_MARGIN) -> bool:
    """Whether every joint angle of q [rad] lies at least ``margin`` [rad] inside its position limits."""
    return all(lim is None or lim[0] + margin <= float(v) <= lim[1] - margin for v, lim in zip(q, limits, strict=True))


def optimize_posture(
    model: ArmModel,
    q0: np.ndarray,
    stiffness: tuple[float, ...],
    objective: str = "pd-error",
    span: float = 3.0,
    samples: int = 601,
    max_condition: float = MAX_CONDITION,
) -> PostureChoice:
    """Search the self-motion through q0 (extra coordinate within +-span [rad]) for the best ``objective``.

    Each direction of the self-motion is followed until it leaves the workspace,
    meets a singularity, J's condition number exceeds ``max_condition``, or a
    joint comes within the agents' margin of its position limit.
    """
    if objective not in OBJECTIVES:
        raise ConfigError(f"unknown objective {objective!r}; valid: {', '.join(OBJECTIVES)}")
    spec = model.spec
    if spec.extra is None:
        from dicontrol.model.robots import ROBOTS

        with_extra = ", ".join(sorted(r for r, sp in ROBOTS.items() if sp.extra is not None))
        raise ConfigError(
            f"{spec.name} has no redundancy to use (no extra task coordinate); robots with one: {with_extra}"
        )
    i_extra = spec.task.index(spec.extra)
    K_x = np.diag(stiffness)
    cond0 = float(np.linalg.cond(model.task_jacobian(q0)))
    if cond0 > max_condition:
        raise ConfigError(
            f"cond(J) is already {cond0:.1f} at the start posture, above the bound {max_condition:g}: "
            "start elsewhere or raise the bound"
        )

    def index_at(q: np.ndarray) -> float:
        return posture_objectives(model, q, K_x)[objective]

    limits = model_facts(spec).joint_limits
    if not within_limits(q0, limits):
        raise ConfigError(
            f"the start posture {np.round(q0, 4).tolist()} is not {LIMIT_MARGIN} rad inside the "
            f"joint limits {list(limits)}"
        )
    x0 = model.task_pose(q0)
    best_q, best_index, best_extra = q0.copy(), index_at(q0), float(x0[i_extra])
    # Continuation from q0 in both directions keeps to one branch of the inverse kinematics.
    for direction in (1.0, -1.0):
        q = q0.copy()
        for value in x0[i_extra] + direction * np.linspace(0.0, span, samples // 2 + 1)[1:]:
            target = x0.copy()
            target[i_extra] = value
            try:
                q = solve_task_pose(model, target, q)
            except (DicError, np.linalg.LinAlgError):
                break  # the self-motion ends (singularity or out of reach)
            if np.linalg.cond(model.task_jacobian(q)) > max_condition or not within_limits(q, limits):
                break
            idx = index_at(q)
            if idx < best_index:
                best_q, best_index, best_extra = q.copy(), idx, float(value)
    before, after = posture_objectives(model, q0, K_x), posture_objectives(model, best_q, K_x)
    return PostureChoice(
        q0.copy(),
        best_q,
        float(x0[i_extra]),
        best_extra,
        before["coupling"],
        after["coupling"],
        before["pd-error"],
        after["pd-error"],
    )


POSE_TOLERANCE_M = 1e-4  # [m]: a pose coordinate outside the task must come out this close to what was asked
POSE_TOLERANCE_RAD = 1e-3  # [rad]
POSE_STEPS = 10  # a pose is reached from the current one in this many Newton solves (one branch of the IK)


def solve_pose(
    model: ArmModel,
    pose: tuple[float, ...],
    q_from: np.ndarray,
    limits: tuple[tuple[float, float] | None, ...],
    max_condition: float = MAX_CONDITION,
) -> np.ndarray:
    """The posture [rad], shape (n,), that puts the end effector at ``pose``, from the posture ``q_from``.

    Args:
        model: The arm.
        pose: Position (x, y, z) [m], world frame, and optionally the orientation as a world-frame rotation
            vector (rx, ry, rz) [rad] (R = exp(r)); without it the orientation the task controls stays as
            at ``q_from``.
        q_from: The current equilibrium [rad], shape (n,): the path starts there, and a redundant arm's
            extra coordinate (a joint angle) keeps its value.
        limits: Each joint's position limits [rad] (None: none); the posture must be LIMIT_MARGIN inside.
        max_condition: The largest cond(J) accepted at the posture.

    Raises DicError naming why no such posture is accepted: out of reach (Newton finds none), a coordinate
    the arm's task cannot set (a planar arm's y) asked for another value than the arm reaches, a joint
    limit, or a near singularity.
    """
    if len(pose) not in (3, 6) or not all(np.isfinite(pose)):
        raise DicError(f"a pose is 3 numbers (x, y, z [m]) or 6 (and rx, ry, rz [rad]), finite; got {list(pose)}")
    task = model.task_space
    q_from = np.asarray(q_from, dtype=float)
    start = model.task_pose(q_from)
    goal = start.copy()
    R_goal = pin.exp3(np.array(pose[3:], dtype=float)) if len(pose) == 6 else None
    for i, c in enumerate(task.names):
        if c in ("x", "y", "z"):
            goal[i] = pose["xyz".index(c)]
        elif R_goal is not None and c == "phi":
            goal[i] = rotation_to_phi(R_goal)
        elif R_goal is not None and c in ("rx", "ry", "rz"):
            goal[i] = rotation_vector(R_goal @ task.R_ref.T)["xyz".index(c[1])]
    q = q_from.copy()
    where = f"the pose {np.round(pose, 6).tolist()}"
    try:
        for s in np.linspace(0.0, 1.0, POSE_STEPS + 1)[1:]:
            q = solve_task_pose(model, start + s * task.difference(goal, start), q)
    except (DicError, np.linalg.LinAlgError):
        raise DicError(
            f"{where} is out of reach: no posture puts the end effector there from {np.round(q_from, 4).tolist()}"
        ) from None
    reached, R = model.ee_position(q), model.ee_rotation(q)
    off = np.abs(reached - np.array(pose[:3]))
    if off.max() > POSE_TOLERANCE_M:
        c = "xyz"[int(off.argmax())]
        raise DicError(
            f"{where}: {model.spec.name}'s task ({', '.join(task.names)}) does not set {c}; the arm "
            f"reaches {c} = {reached['xyz'.index(c)]:.6g} m there, not {pose['xyz'.index(c)]:.6g}"
        )
    if R_goal is not None:
        angle = float(np.linalg.norm(rotation_vector(R_goal @ R.T)))
        if angle > POSE_TOLERANCE_RAD:
            raise DicError(
                f"{where}: {model.spec.name}'s task ({', '.join(task.names)}) cannot set that "
                f"orientation; the closest it reaches is {angle:.4g} rad away"
            )
    if not within_limits(q, limits):
        raise DicError(
            f"{where} needs the posture {np.round(q, 4).tolist()}, not {LIMIT_MARGIN} rad inside the "
            f"joint limits {list(limits)}"
        )
    cond = float(np.linalg.cond(model.task_jacobian(q)))
    if cond > max_condition:
        raise DicError(f"{where} is too near a singularity: cond(J) = {cond:.1f} there, above {max_condition:g}")
    return q
