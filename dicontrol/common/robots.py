"""Robot catalogue: one model file per robot, read by MuJoCo and by Pinocchio."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from dicontrol.common.chain_model import (
    MAX_JOINTS,
    MIN_JOINTS,
    chain_joints,
    chain_model_path,
    chain_q0,
    chain_stiffness,
    chain_task,
    is_chain,
)
from dicontrol.common.errors import ConfigError, ModelError

MODELS_DIR = Path(__file__).resolve().parent / "models"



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

    def __post_init__(self) -> None:
        from coupler.task_space import validate_task

        try:
            validate_task(self.task, len(self.q0))
        except ValueError as exc:
            raise ModelError(f"{self.name}: {exc}") from None
        if len(self.task) != len(self.q0) or len(self.stiffness) != len(self.task):
            raise ModelError(f"{self.name}: task, q0 and stiffness must have one entry per joint")
        if self.max_velocity is not None and (len(self.max_velocity) != len(self.q0)
                                              or min(self.max_velocity) <= 0):
            raise ModelError(f"{self.name}: max_velocity needs one positive entry per joint")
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
            "source": self.source,
        }


ROBOTS: dict[str, RobotSpec] = {
    "planar2r": RobotSpec(
        name="planar2r",
        model_path=MODELS_DIR / "planar2r.xml",
        ee_site="ee",
        task=("x", "z"),
        q0=(0.5, -1.3),
        stiffness=(400.0, 250.0),
        reported=False,  # the fast tests' arm; planar3r is the report's planar arm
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
    "grla": RobotSpec(
        name="grla",
        model_path=MODELS_DIR / "grla.xml",
        ee_site="ee",
        task=("x", "y", "z", "q2"),
        q0=(0.3, -0.5, 0.4, 1.2),
        stiffness=(2000.0, 2000.0, 2000.0, 300.0),
        extra="q2",
        locked=("w1", "w2", "w3"),
        source="layout after the Sarcos GRLA (paper, sec. 5), wrist locked; dimensions chosen, see the model file",
    ),
    "panda": RobotSpec(
        name="panda",
        model_path=MODELS_DIR / "panda.xml",
        ee_site="ee",
        task=("x", "y", "z", "rx", "ry", "rz", "q2"),
        q0=(0.1, -0.3, 0.2, -2.2, 0.3, 2.0, 0.5),
        stiffness=(800.0, 800.0, 800.0, 40.0, 40.0, 40.0, 20.0),
        extra="q2",
        max_velocity=(2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),  # Franka's datasheet
        source="Franka's DH table; link inertias of Gaz et al., RA-L 2019",
    ),
}


REPORT_ROBOTS = tuple(name for name, spec in ROBOTS.items() if spec.reported)  # `dic report --robots`

# Velocity limit of the arms without a published one [rad/s]: chosen well above what their
# experiments reach (under 1 rad/s), well below what a runaway reaches within a second.
DEFAULT_MAX_VELOCITY = 3.0


def velocity_limits(spec: RobotSpec) -> tuple[float, ...]:
    """Each joint's velocity limit [rad/s], shape (n,)."""
    return spec.max_velocity if spec.max_velocity is not None else (DEFAULT_MAX_VELOCITY,) * spec.joints


CHAINS = f"chainN (N = {MIN_JOINTS}..{MAX_JOINTS}, a synthetic planar chain for benchmarks)"


def get_robot(name: str) -> RobotSpec:
    """Return the catalogue entry for ``name``, a synthetic chain, or the arm of a settings file (``FILE.yaml``,
    dicontrol.common.arm_file); raise ConfigError naming the valid robots."""
    from dicontrol.common.arm_file import is_arm_file, read_arm_file

    if is_arm_file(name):
        return read_arm_file(name)
    if is_chain(name):
        try:
            n = chain_joints(name)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        return RobotSpec(name=name, model_path=chain_model_path(n), ee_site="ee", task=chain_task(n),
                         q0=chain_q0(n), stiffness=chain_stiffness(n),
                         source="synthetic planar chain, dicontrol/common/chain_model.py")
    try:
        return ROBOTS[name]
    except KeyError:
        raise ConfigError(
            f"unknown robot {name!r}; valid robots: {', '.join(sorted(ROBOTS))}, {CHAINS}, or an arm's settings "
            f"file FILE.yaml (dic import-model)"
        ) from None
