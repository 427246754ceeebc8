"""The choices an import makes where the source says nothing: task coordinates, the extra coordinate of a
redundant arm, the start posture q0 and the default stiffness. Pure functions of the arm's model.

- Task: a 6-joint arm holds the full pose (x, y, z, rx, ry, rz); a 7-joint arm the pose and ``q2``, the
  angle of its third joint, as the catalogue's panda (the upper-arm rotation, the usual name of the
  elbow's self-motion: with it fixed, the other six joints form a non-redundant arm); other arms name
  their task with ``--task``.
- q0: among seeded samples of postures inside the joint limits (each angle within +-pi), with gravity
  needing at most half of each joint's torque limit, the one whose task Jacobian is best conditioned
  (far from singularities, where the joint gains J^T K J stay moderate).
- Stiffness: the catalogue panda's: 800 N/m along x, y, z, 40 N m/rad about each axis, 20 N m/rad on a
  joint-angle coordinate, 15 N m/rad on a planar arm's phi.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from coupler.task_space import joint_coordinate
from dicontrol.common.errors import ModelError
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robot_spec import RobotSpec

POSE = ("x", "y", "z", "rx", "ry", "rz")
STIFFNESS = {"x": 800.0, "y": 800.0, "z": 800.0, "rx": 40.0, "ry": 40.0, "rz": 40.0, "phi": 15.0}
JOINT_STIFFNESS = 20.0  # [N m/rad] on a q<i> coordinate
SAMPLES = 3000
GRAVITY_SHARE = 0.5  # of each joint's torque limit, at most, at q0


def default_stiffness(task: tuple[str, ...]) -> tuple[float, ...]:
    """The default stiffness of each task coordinate [N/m or N m/rad], shape (m,)."""
    return tuple(JOINT_STIFFNESS if joint_coordinate(c) is not None else STIFFNESS[c] for c in task)


def default_task(n: int, task: tuple[str, ...] | None) -> tuple[tuple[str, ...], str | None]:
    """(task, extra coordinate) of an arm of n joints: ``task`` if given (its one joint-angle coordinate, if
    any, the extra), else the module docstring's default."""
    if task is not None:
        extras = [c for c in task if joint_coordinate(c) is not None]
        return tuple(task), extras[0] if len(extras) == 1 else None
    if n == 6:
        return POSE, None
    if n == 7:
        return (*POSE, "q2"), "q2"
    raise ModelError(
        f"the arm has {n} joints: give its task coordinates with --task (e.g. x,z,phi for a planar "
        f"3-joint arm; one per joint; 6 and 7 joints have a default)"
    )


def choose_posture(
    spec: RobotSpec,
    torque_limits: tuple[float, ...],
    limits: tuple[tuple[float, float] | None, ...],
    task: tuple[str, ...] | None,
    q0: tuple[float, ...] | None,
    seed: int = 0,
) -> tuple[tuple[str, ...], str | None, tuple[float, ...], float]:
    """(task, extra, q0 [rad], cond(J) at q0): the task's default and the best-conditioned posture (module
    docstring); a ``q0`` given is kept. ``spec`` is the arm with any task of the right length (only its
    model, ee site and locked joints are used).
    """
    n = spec.joints
    task, extra = default_task(n, task)
    model = ArmModel(replace(spec, task=task, extra=extra, q0=(0.0,) * n, stiffness=(1.0,) * n))
    tau_max = np.array(torque_limits)
    if q0 is not None:
        postures = np.array([q0], dtype=float)
    else:
        rng = np.random.default_rng(seed)
        lo = np.array([max(-np.pi, lim[0]) if lim else -np.pi for lim in limits])
        hi = np.array([min(np.pi, lim[1]) if lim else np.pi for lim in limits])
        margin = np.minimum(0.1, 0.25 * (hi - lo))
        postures = rng.uniform(lo + margin, hi - margin, size=(SAMPLES, n))
    best: tuple[float, np.ndarray] | None = None
    for q in postures:
        if q0 is None and np.any(np.abs(model.gravity(q)) > GRAVITY_SHARE * tau_max):
            continue
        cond = float(np.linalg.cond(model.task_jacobian(q)))
        if best is None or cond < best[0]:
            best = (cond, q)
    if best is None:
        raise ModelError(
            f"no posture of {SAMPLES} samples inside the joint limits holds gravity with at most "
            f"{GRAVITY_SHARE:.0%} of the torque limits {list(torque_limits)}: give --q0"
        )
    cond, q = best
    if not np.isfinite(cond) or cond > 1e8:
        raise ModelError(f"the task {task} is singular at q0 {np.round(q, 4).tolist()}: give another --q0 or --task")
    return task, extra, tuple(round(float(v), 4) for v in q), cond
