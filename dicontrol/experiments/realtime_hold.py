"""`dic experiment realtime-hold`: the arm held in real time under a few pushes, its late share and its stiffness.

The arm is launched in real time (the plant on the wall clock, never waiting). Over ``duration_s`` it is
pushed ``pushes`` times along one task coordinate: each push holds a force F = K_axis x HOLD_DISPLACEMENT
for half a push cycle, then the arm rests for the other half. The displacement of a push is the mean pose
over the last HOLD_MEAN_S of the push less the mean over the last HOLD_MEAN_S of the rest before it; the
stiffness measured along the axis is F over it, averaged over the pushes. The plant's late command
periods over the whole run give the late share (docs/wire.md, stats/plant).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from coupler.task_space import task_to_wrench
from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import HOLD_PUSHES, HOLD_S
from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.harness import launched, progress
from dicontrol.protocol.part_stats import plain

HOLD_DISPLACEMENT = 2e-3  # the push's displacement at the desired stiffness [m, or rad on a rotation]
HOLD_MEAN_S = 0.5  # the window a rest's or a push's pose is averaged over, at its end [s]
LATE_TARGET = 0.03  # this project's target: at most 3 % of the command periods late
STIFFNESS_TARGET = 0.02  # and the stiffness along the axis within 2 % of the desired one


@dataclass(frozen=True)
class RealtimeHoldResult:
    """A real-time hold.

    Attributes:
        robot, pd_loop: The arm and the split.
        axis: The pushed task coordinate.
        duration_s: The wall time the arm was held [s].
        pushes: Pushes made.
        force: The push's force (or torque) along the axis [N or N m].
        stiffness_desired: K_x along the axis [N/m or N m/rad].
        stiffness_measured: Force over displacement, the mean over the pushes [N/m or N m/rad].
        stiffness_error: |measured - desired| / desired.
        late_share: Late command periods over all, every joint together (None: the plant gave no count).
        safe_stop: The plant's safe stop, or None.
        passed: Late share and stiffness error within this project's targets, and no safe stop.
    """

    robot: str
    pd_loop: str
    axis: str
    duration_s: float
    pushes: int
    force: float
    stiffness_desired: float
    stiffness_measured: float
    stiffness_error: float
    late_share: float | None
    safe_stop: dict[str, Any] | None
    passed: bool

    def summary(self) -> str:
        late = "unknown" if self.late_share is None else f"{100 * self.late_share:.2f} %"
        return (
            f"realtime-hold on {self.robot} (--pd-loop {self.pd_loop}), {self.duration_s:g} s, {self.pushes} "
            f"pushes along {self.axis}: late command periods {late} (target at most {100 * LATE_TARGET:g} %); "
            f"stiffness {self.stiffness_measured:.1f} against {self.stiffness_desired:g} "
            f"({100 * self.stiffness_error:.2f} %, target {100 * STIFFNESS_TARGET:g} %)"
            + ("; SAFE STOP" if self.safe_stop else "")
            + f": {'PASS' if self.passed else 'FAIL'}"
        )


def check_hold(cfg: SystemConfig, duration_s: float, pushes: int, axis: str | None) -> tuple[tuple[str, ...], str]:
    """The arm's task coordinates and the pushed one; DicError saying why the hold cannot run as asked."""
    from dicontrol.model.robots import get_robot

    if pushes < 1:
        raise DicError(f"--pushes must be at least 1, got {pushes}")
    if duration_s / (2 * pushes) < 2 * HOLD_MEAN_S:
        raise DicError(
            f"--duration {duration_s:g} s is too short for {pushes} pushes: each rest and each push "
            f"needs {2 * HOLD_MEAN_S:g} s at least"
        )
    task = get_robot(cfg.robot).task
    axis = axis or task[0]
    if axis not in task:
        raise DicError(f"--axis {axis} is not a task coordinate of {cfg.robot} ({', '.join(task)})")
    return task, axis


def measure_realtime_hold(
    cfg: SystemConfig, out_dir: Path, duration_s: float = HOLD_S, pushes: int = HOLD_PUSHES, axis: str | None = None
) -> RealtimeHoldResult:
    """Hold ``cfg``'s arm in real time for ``duration_s`` under ``pushes`` pushes along ``axis`` (default the first
    task coordinate), on launched processes (their log in ``out_dir``)."""
    task, axis = check_hold(cfg, duration_s, pushes, axis)
    cfg = replace(cfg, mode="realtime")
    half = duration_s / (2 * pushes)
    i = task.index(axis)
    force = cfg.stiffness[i] * HOLD_DISPLACEMENT
    f = np.zeros(len(task))
    f[i] = force
    w = task_to_wrench(task, f)
    zero = np.zeros(3)
    measured: list[float] = []
    with launched(cfg, out_dir, f"realtime-hold on {cfg.robot}, {duration_s:g} s, {pushes} pushes along {axis}") as h:
        client, run = h.client, h.run
        run.wait_pair(0)

        def mean_pose_after(seconds: float) -> np.ndarray:
            """The mean pose along the axis over the last HOLD_MEAN_S of the next ``seconds`` of wall time."""
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                run.check()
                time.sleep(min(0.05, max(0.0, end - time.monotonic())))
            newest = run.wait_pair(0)[0].k
            pairs = client.pairs_since(newest - round(HOLD_MEAN_S / cfg.dt))
            return np.mean([run.pose_of(p)[i] for p in pairs])

        for n in range(pushes):
            rest = mean_pose_after(half)
            client.set_wrench(w[:3], w[3:])
            pushed = mean_pose_after(half)
            client.set_wrench(zero, zero)
            measured.append(force / (pushed - rest) if pushed != rest else float("inf"))
            progress(f"  push {n + 1}/{pushes}: {1e3 * (pushed - rest):.3f} (x1e-3) -> stiffness {measured[-1]:.1f}")
    plant = h.plant_stats
    k_meas = float(np.mean(measured))
    k_des = float(cfg.stiffness[i])
    error = abs(k_meas - k_des) / k_des
    share = None if plant is None else plant.late_share
    safe_stop = None if plant is None else plain(plant.safe_stop)
    passed = bool(safe_stop is None and share is not None and share <= LATE_TARGET and error <= STIFFNESS_TARGET)
    return RealtimeHoldResult(
        cfg.robot, cfg.pd_loop, axis, duration_s, pushes, force, k_des, k_meas, error, share, safe_stop, passed
    )


def run_realtime_hold(
    cfg: SystemConfig, out_dir: Path, duration_s: float = HOLD_S, pushes: int = HOLD_PUSHES, axis: str | None = None
) -> RealtimeHoldResult:
    """`dic experiment realtime-hold`: measure, write ``out_dir/results.json``."""
    out_dir.mkdir(parents=True, exist_ok=True)
    cfg = replace(cfg, mode="realtime")
    r = measure_realtime_hold(cfg, out_dir, duration_s, pushes, axis)
    (out_dir / "results.json").write_text(
        json.dumps({"experiment": "realtime-hold", **asdict(r), "config": cfg.to_dict()}, indent=2)
    )
    return r
