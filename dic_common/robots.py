"""Robot catalogue: one model file per robot, read by MuJoCo and by Pinocchio."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dic_common.errors import ConfigError

MODELS_DIR = Path(__file__).resolve().parent / "models"

# Rows of the 6-D frame Jacobian (LOCAL_WORLD_ALIGNED: vx, vy, vz, wx, wy, wz)
# that make up each task coordinate.
_ROW = {"x": 0, "y": 1, "z": 2, "phi": 4}


@dataclass(frozen=True)
class RobotSpec:
    """What every process needs to know about one robot.

    Attributes:
        name: Catalogue name, e.g. ``"planar3r"``.
        model_path: Absolute path of the MJCF file (the single source of truth).
        ee_site: MJCF site name of the end effector (also a Pinocchio frame).
        task: Task coordinate names, in the order of stiffness/damping lists.
        q0: Default start and equilibrium posture in [rad], shape (n,).
        stiffness: Default diagonal task stiffness, [N/m] for x/y/z, [N m/rad] for angles.
        extra: The task coordinate added to make J square (end of section 4), whose
            value redundancy leaves free; None when the arm has no redundancy.
    """

    name: str
    model_path: Path
    ee_site: str
    task: tuple[str, ...]
    q0: tuple[float, ...]
    stiffness: tuple[float, ...]
    extra: str | None = None

    @property
    def joints(self) -> int:
        """Number of active joints (one agent each)."""
        return len(self.q0)

    @property
    def task_rows(self) -> tuple[int, ...]:
        """Row indices of the task coordinates in the 6-D frame Jacobian."""
        return tuple(_ROW[c] for c in self.task)

    def to_json(self) -> dict[str, object]:
        """The public description printed by ``dic robots --json``."""
        return {
            "name": self.name,
            "model": str(self.model_path),
            "ee_site": self.ee_site,
            "joints": self.joints,
            "task": list(self.task),
        }


ROBOTS: dict[str, RobotSpec] = {
    "planar2r": RobotSpec(
        name="planar2r",
        model_path=MODELS_DIR / "planar2r.xml",
        ee_site="ee",
        task=("x", "z"),
        q0=(0.5, -1.3),
        stiffness=(400.0, 250.0),
    ),
    "planar3r": RobotSpec(
        name="planar3r",
        model_path=MODELS_DIR / "planar3r.xml",
        ee_site="ee",
        task=("x", "z", "phi"),
        q0=(0.5, -1.2, 0.6),
        stiffness=(400.0, 250.0, 15.0),
        extra="phi",
    ),
}


def get_robot(name: str) -> RobotSpec:
    """Return the catalogue entry for ``name``; raise ConfigError naming the valid robots."""
    try:
        return ROBOTS[name]
    except KeyError:
        raise ConfigError(
            f"unknown robot {name!r}; valid robots: {', '.join(sorted(ROBOTS))}"
        ) from None


def torque_limits(spec: RobotSpec) -> tuple[float, ...]:
    """Actuator torque limit of each joint [N m], from the model's actuator forcerange."""
    import xml.etree.ElementTree as ET

    root = ET.parse(spec.model_path).getroot()
    joint_names = [j.get("name") for j in root.find("worldbody").iter("joint")]  # type: ignore[union-attr]
    limits: dict[str, float] = {}
    for act in root.iter("actuator"):
        for a in act:
            lo, hi = (float(v) for v in (a.get("forcerange") or "").split())
            limits[str(a.get("joint"))] = max(abs(lo), abs(hi))
    missing = [j for j in joint_names if j not in limits]
    if missing:
        raise ValueError(f"{spec.model_path}: joints {missing} have no actuator with a forcerange")
    return tuple(limits[str(j)] for j in joint_names)
