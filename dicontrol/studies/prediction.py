"""What the linear model predicts for a study point: its loop's stability with the point's link delays.

The model (coupler/delay_margin.py, coupler/drive_delay_margin.py) is the arm linearized at rest at q0
with one fixed delay per link class: every angle link alike, every sensing link alike, every command
link alike, in whole control steps (lockstep rounds a delay to the nearest step). A point whose rules
give the links of one class different delays has no prediction. Jitter, loss, duplicates and
reordering are not modelled: the prediction of such a point is that of its fixed delays alone, and it
says so (``nominal`` false).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from dicontrol.common.errors import ConfigError
from dicontrol.config.impairments import concrete_links, resolve
from dicontrol.config.system_config import SystemConfig

MODELLED = ("angle", "sense", "cmd")  # the link classes of the loop (gains, wrench, state: not in its dynamics)


@dataclass(frozen=True)
class ModelDelays:
    """A point's links as the model sees them.

    Attributes:
        angle_steps, sense_steps, cmd_steps: The fixed delay of every link of the class [control steps].
        nominal: Whether that is all there is (no jitter, loss, duplicates or reordering on any link).
    """

    angle_steps: int
    sense_steps: int
    cmd_steps: int
    nominal: bool


def model_delays(cfg: SystemConfig) -> ModelDelays | None:
    """The point's delays per modelled class, or None where the links of one class differ."""
    rules = cfg.impairment_rules
    steps: dict[str, int] = {}
    nominal = True
    for link, src, dst in concrete_links(len(cfg.q0)):
        imp = resolve(rules, link, src, dst)
        nominal = nominal and imp.jitter_s == 0 and imp.loss == 0 and imp.dup == 0 and not imp.reorder
        if link not in MODELLED:
            continue
        d = round(imp.delay_s / cfg.dt)
        if steps.setdefault(link, d) != d:
            return None
    return ModelDelays(steps.get("angle", 0), steps.get("sense", 0), steps.get("cmd", 0), nominal)


@functools.lru_cache(maxsize=64)
def _arm_and_gains(cfg: SystemConfig) -> tuple[object, np.ndarray, np.ndarray]:
    from dicontrol.experiments.delay_margin import linear_arm
    from dicontrol.model.arm_model import ArmModel
    from dicontrol.model.robots import get_robot
    from orchestrator.gain_schedule import Desired, joint_gains

    K, B = joint_gains(ArmModel(get_robot(cfg.robot)), Desired.from_config(cfg), np.array(cfg.q0))
    return linear_arm(cfg), K, B


def predicted_growth_per_s(cfg: SystemConfig) -> float | None:
    """Growth rate [1/s] of the point's slowest mode in the linear model (> 0: unstable), or None where the
    model does not hold the point (its links of a class differ, or its control law has no linear model)."""
    from coupler.loop_stability import growth_rate_per_s
    from dicontrol.experiments.delay_margin import check_linear_model, loop_with_delays

    delays = model_delays(cfg)
    if delays is None:
        return None
    try:
        check_linear_model(cfg)
    except ConfigError:
        return None
    base = _model_key(cfg)
    arm, K, B = _arm_and_gains(base)
    loop = loop_with_delays(cfg, K, B, delays.angle_steps, delays.sense_steps, delays.cmd_steps)
    return growth_rate_per_s(arm, loop)  # type: ignore[arg-type]


def predicted_rms_error(cfg: SystemConfig, step: Mapping[str, Any]) -> float | None:
    """The step response's RMS against eq. 24 along its axis, as a fraction of the steady state, on the linear
    loop with the point's fixed delays (coupler/loop_response.py), or None where the model does not hold it
    or the point has jitter, loss, duplicates or reordering (not modelled).

    ``step``: the experiment's results (measure_step_response's fields): its force, axis, onset step (the
    loop's phase at the step matters), window and eq. 24's terms.
    """
    from coupler.loop_response import torque_step_response
    from coupler.step_response import model_step_response
    from dicontrol.experiments.delay_margin import check_linear_model, loop_with_delays
    from dicontrol.model.arm_model import ArmModel
    from dicontrol.model.robots import get_robot

    delays = model_delays(cfg)
    if delays is None or not delays.nominal:
        return None
    try:
        check_linear_model(cfg)
    except ConfigError:
        return None
    arm, K, B = _arm_and_gains(_model_key(cfg))
    loop = loop_with_delays(cfg, K, B, delays.angle_steps, delays.sense_steps, delays.cmd_steps)
    J = ArmModel(get_robot(cfg.robot)).task_jacobian(np.array(cfg.q0, dtype=float))  # (m, n)
    force = np.array(step["force"], dtype=float)
    steps = round(step["window_s"] / cfg.dt)
    q = torque_step_response(arm, loop, J.T @ force, steps, first_phase=step["onset_step"] % loop.decoupler_period)  # type: ignore[arg-type]
    t = np.arange(steps + 1) * cfg.dt
    theory = model_step_response(
        np.array(step["cartesian_inertia"]) + np.array(step["added_inertia"]),
        np.array(step["B_x"]),
        np.array(step["K_x"]),
        force,
        t,
    )
    axis = step["task"].index(step["axis"])
    steady = float(np.linalg.solve(np.array(step["K_x"]), force)[axis])
    x = q @ J.T
    return float(np.sqrt(np.mean((x[:, axis] - theory[:, axis]) ** 2)) / abs(steady))


def _model_key(cfg: SystemConfig) -> SystemConfig:
    """``cfg`` less what the arm's linear model and gains do not depend on (its links, its seed): one model
    per arm, posture and impedance in a study."""
    from dataclasses import replace

    return replace(cfg, impairments=(), seed=0)
