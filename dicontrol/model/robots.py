"""Robot catalogue: one model file per robot, read by MuJoCo and by Pinocchio."""

from __future__ import annotations

from pathlib import Path

from dicontrol.common.errors import ConfigError
from dicontrol.model.chain_model import (
    CHAIN_DAMPING_RATIO,
    MAX_JOINTS,
    MIN_JOINTS,
    chain_joints,
    chain_model_path,
    chain_q0,
    chain_stiffness,
    chain_task,
    is_chain,
)
from dicontrol.model.robot_spec import RobotSpec

MODELS_DIR = Path(__file__).resolve().parent / "models"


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

CHAINS = f"chainN (N = {MIN_JOINTS}..{MAX_JOINTS}, a synthetic planar chain for benchmarks)"


def get_robot(name: str) -> RobotSpec:
    """Return the catalogue entry for ``name``, a synthetic chain, or the arm of a settings file (``FILE.yaml``,
    dicontrol.model.arm_file); raise ConfigError naming the valid robots."""
    from dicontrol.model.arm_file import is_arm_file, read_arm_file

    if is_arm_file(name):
        return read_arm_file(name)
    if is_chain(name):
        try:
            n = chain_joints(name)
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        return RobotSpec(
            name=name,
            model_path=chain_model_path(n),
            ee_site="ee",
            task=chain_task(n),
            q0=chain_q0(n),
            stiffness=chain_stiffness(n),
            source="synthetic planar chain, dicontrol/model/chain_model.py",
            damping_ratio=CHAIN_DAMPING_RATIO,
        )
    try:
        return ROBOTS[name]
    except KeyError:
        raise ConfigError(
            f"unknown robot {name!r}; valid robots: {', '.join(sorted(ROBOTS))}, {CHAINS}, or an arm's settings "
            f"file FILE.yaml (dic import-model)"
        ) from None
