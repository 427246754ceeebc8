"""What every process needs to know about one robot (RobotSpec), whether from the catalogue or a settings file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dicontrol.common.errors import ModelError


@dataclass(frozen=True)
class RobotSpec:
    """What every process needs to know about one robot.

    Attributes:
        name: Catalogue name, e.g. ``"planar3r"``.
        model_path: Absolute path of the MJCF file (the single source of truth).
        ee_site: MJCF site name of the end effector (also a Pinocchio frame).
        task: Task coordinate names (coupler.task_space), in the order of stiffness/damping lists.
        q0: Default start and equilibrium posture in [rad], shape (n,).
        stiffness: Default diagonal task stiffness, [N/m] for x/y/z, [N m/rad] for angles.
        extra: The task coordinate added to make J square (end of section 4), whose
            value redundancy leaves free; None when the arm has no redundancy.
        locked: Joints of the model file held rigidly at angle 0 (e.g. a locked wrist);
            both engines remove them, so ``joints`` counts the others.
        source: Where the model's numbers come from (printed by ``dic robots``).
        max_velocity: Each joint's velocity limit [rad/s], shape (n,); beyond it the plant
            stops the arm (SystemConfig.velocity_limit_scale). None: DEFAULT_MAX_VELOCITY.
        reported: Whether `dic report` runs it when not told which arms (REPORT_ROBOTS).
        damping_ratio: The damping ratio of its default task damping (1: critical for its task-space inertia
            at q0; the synthetic chains' is lower, dicontrol/model/chain_model.py).
    """

    name: str
    model_path: Path
    ee_site: str
    task: tuple[str, ...]
    q0: tuple[float, ...]
    stiffness: tuple[float, ...]
    extra: str | None = None
    locked: tuple[str, ...] = ()
    source: str = ""
    max_velocity: tuple[float, ...] | None = None
    reported: bool = True
    damping_ratio: float = 1.0

    def __post_init__(self) -> None:
        from coupler.task_space import validate_task

        try:
            validate_task(self.task, len(self.q0))
        except ValueError as exc:
            raise ModelError(f"{self.name}: {exc}") from None
        if len(self.task) != len(self.q0) or len(self.stiffness) != len(self.task):
            raise ModelError(f"{self.name}: task, q0 and stiffness must have one entry per joint")
        if self.max_velocity is not None and (len(self.max_velocity) != len(self.q0) or min(self.max_velocity) <= 0):
            raise ModelError(f"{self.name}: max_velocity needs one positive entry per joint")
        if not self.damping_ratio > 0:
            raise ModelError(f"{self.name}: damping_ratio must be positive, not {self.damping_ratio}")
        if self.extra is not None and self.extra not in self.task:
            raise ModelError(f"{self.name}: extra coordinate {self.extra!r} is not in the task {self.task}")

    @property
    def joints(self) -> int:
        """Number of active joints (one agent each)."""
        return len(self.q0)

    def to_json(self) -> dict[str, object]:
        """The public description printed by ``dic robots --json``."""
        return {
            "name": self.name,
            "model": str(self.model_path),
            "ee_site": self.ee_site,
            "joints": self.joints,
            "task": list(self.task),
            "extra": self.extra,
            "locked_joints": list(self.locked),
            "q0": list(self.q0),
            "stiffness": list(self.stiffness),
            "damping_ratio": self.damping_ratio,
            "source": self.source,
        }


# Velocity limit of the arms without a published one [rad/s]: chosen well above what their
# experiments reach (under 1 rad/s), well below what a runaway reaches within a second.
DEFAULT_MAX_VELOCITY = 3.0


def velocity_limits(spec: RobotSpec) -> tuple[float, ...]:
    """Each joint's velocity limit [rad/s], shape (n,)."""
    return spec.max_velocity if spec.max_velocity is not None else (DEFAULT_MAX_VELOCITY,) * spec.joints
