"""`dic experiment step-response`: a step force and the theory of eq. 24 beside it (figs. 6-7).

The distributed system is launched with ground truth published every control
step; once the arm rests, a step force is applied along one task axis and
every task coordinate is recorded. The theoretical response is
((D + M_x) s^2 + B_x s + K_x)^-1 F with D = J^-T D_theta J^-1 the arm's own
inertia at the start posture (eqs. 21, 24), computed exactly.
"""

from __future__ import annotations

import csv
import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from coupler.impedance import cartesian_inertia
from coupler.step_response import model_step_response
from coupler.task_space import task_to_wrench
from dicontrol.bus.zenoh_bus import BusOptions
from dicontrol.common.errors import ConfigError, DicError
from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.figures import unit_of
from dicontrol.experiments.harness import launched, progress
from dicontrol.experiments.result import ExperimentResult
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot

TOL_RMS = 0.03  # acceptance: RMS(x_measured - x_theory) over the window / |x_ss|
WINDOW_S = 2.0
STEP_DISPLACEMENT = 0.01  # steady-state displacement of the step [m] or [rad]: large against friction,
# small against the linearization error of section 4


def rms_relative(measured: np.ndarray, theory: np.ndarray, steady: float) -> float:
    """RMS of measured - theory, relative to |steady| [-]."""
    return float(np.sqrt(np.mean((measured - theory) ** 2)) / abs(steady))


@dataclass(frozen=True)
class StepResponseResult(ExperimentResult):
    """One step response: results.json's fields, and the time series they were computed from.

    Attributes:
        fields: What results.json holds (``rms_error_relative`` per task coordinate, ``passed``, ...).
        t: Time from the step's onset [s], shape (n,).
        measured: Task displacement from the rest pose, shape (n, m), SI units.
        theory: Eq. 24's response to the same step, shape (n, m).
    """

    t: np.ndarray = field(default_factory=lambda: np.empty(0))
    measured: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    theory: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))

    @property
    def rms_error(self) -> float:
        """RMS(measured - eq. 24) along the step's axis over the window, a fraction of the steady state."""
        return float(self.fields["rms_error_relative"][self.fields["axis"]])

    def summary(self) -> str:
        """The lines `dic experiment step-response` prints."""
        f = self.fields
        axis, window_s = f["axis"], f["window_s"]
        lines = [f"\nstep response, {f['robot']}, step along {axis} at q0={f['q0']}"]
        for c, e in f["rms_error_relative"].items():
            if c == axis:
                lines.append(
                    f"  RMS(measured - eq. 24) over {window_s:g} s along {c}: {100 * e:.2f} % of the steady state"
                )
            else:
                lines.append(
                    f"  RMS(measured - eq. 24) over {window_s:g} s along {c}: "
                    f"{1e3 * f['rms_error'][c]:.3f} {unit_of(c, milli=True)}"
                )
        lines.append(
            f"  acceptance (<{100 * TOL_RMS:.0f} % along {axis}, this project's target): "
            f"{'PASS' if self.passed else 'FAIL'}"
        )
        return "\n".join(lines)


def step_axis(cfg: SystemConfig, axis: str, model: ArmModel | None = None) -> int:
    """The task index of the step's ``axis``; ConfigError unless it is a coordinate an end-effector wrench loads."""
    spec = get_robot(cfg.robot)
    if axis not in spec.task:
        raise ConfigError(f"axis {axis!r} is not a task coordinate of {cfg.robot}; valid: {', '.join(spec.task)}")
    i_axis = spec.task.index(axis)
    if i_axis not in (model or ArmModel(spec)).task_space.loadable:
        raise ConfigError(f"axis {axis!r} is a joint angle of {cfg.robot}: no end-effector wrench steps it")
    return i_axis


def run_step_response(
    cfg: SystemConfig,
    out_dir: Path,
    axis: str = "x",
    displacement: float = STEP_DISPLACEMENT,
    window_s: float = WINDOW_S,
    attach: BusOptions | None = None,
    in_process: bool | None = None,
) -> StepResponseResult:
    """Run the experiment on a freshly launched system; write results.json, response.csv, PNG."""
    out_dir.mkdir(parents=True, exist_ok=True)
    r = measure_step_response(cfg, out_dir, axis, displacement, window_s, attach, in_process)
    (out_dir / "results.json").write_text(json.dumps(r.to_dict(), indent=2))
    task = r.fields["task"]
    with open(out_dir / "response.csv", "w", newline="") as fh:
        wr = csv.writer(fh)
        wr.writerow(["t", *[f"{c}_measured" for c in task], *[f"{c}_theory" for c in task]])
        for row in zip(r.t, r.measured, r.theory, strict=True):
            wr.writerow([f"{row[0]:.4f}", *row[1], *row[2]])
    from dicontrol.experiments.figures import plot_step_response

    plot_step_response(r.fields, r.t, r.measured, r.theory, out_dir / "step_response.png")
    return r


def measure_step_response(
    cfg: SystemConfig,
    out_dir: Path,
    axis: str = "x",
    displacement: float = STEP_DISPLACEMENT,
    window_s: float = WINDOW_S,
    attach: BusOptions | None = None,
    in_process: bool | None = None,
) -> StepResponseResult:
    """Apply the step once the arm rests and record the response, on a launched system (its log in ``out_dir``),
    the running arm at ``attach``, or ``in_process``; write nothing else."""
    spec = get_robot(cfg.robot)
    model = ArmModel(spec)
    i_axis = step_axis(cfg, axis, model)
    cfg = replace(cfg, state_rate_hz=cfg.rate_hz)  # ground truth every step: the onset is exact
    q0 = np.array(cfg.start_posture)
    J = model.task_jacobian(q0)
    D_x = cartesian_inertia(J, model.mass_matrix(q0))
    K_x, B_x = np.diag(cfg.stiffness), np.diag(cfg.damping)
    M_x = np.diag(cfg.inertia) if cfg.inertia is not None else np.zeros_like(K_x)  # inertia shaping, eq. 18
    force = np.zeros(len(spec.task))
    force[i_axis] = cfg.stiffness[i_axis] * displacement
    wall0 = time.monotonic()
    with launched(
        cfg, out_dir, f"step-response on {cfg.robot}, step of {force[i_axis]:g} along {axis}", attach, in_process
    ) as h:
        client, run, check = h.client, h.run, h.run.check
        base, _, _ = run.settle(np.zeros(len(spec.task)), displacement, 1e-3, min_s=1.0)
        progress(f"  at rest; applying the step and recording {window_s + 0.5:g} s of simulation")
        k_before = run.wait_pair(0)[0].k
        w = task_to_wrench(spec.task, force)
        client.set_wrench(w[:3], w[3:])
        last = k_before
        horizon = int((window_s + 0.5) / cfg.dt)
        onset: int | None = None
        while onset is None or last < onset + horizon:
            check()
            last = run.wait_pair(last + 1)[0].k
            if onset is None:
                loaded = [p[0].k for p in client.pairs_since(k_before) if any(p[0].wrench)]
                onset = loaded[0] if loaded else None
            if (last - k_before) * cfg.dt > 30.0:
                raise DicError("the step force never showed in plant/state within 30 s of simulation")
        pairs = [p for p in client.pairs_since(onset - 1) if p[0].k <= onset - 1 + horizon]
        client.set_wrench(np.zeros(3), np.zeros(3))
    codes = h.exit_codes
    # The state at step `onset` is the first whose preceding step was loaded: the step began at onset - 1.
    t = np.array([(p[0].k - (onset - 1)) * cfg.dt for p in pairs])
    measured = np.array([h.run.pose_of(p) for p in pairs]) - base
    theory = model_step_response(D_x + M_x, B_x, K_x, force, t)
    steady = np.linalg.solve(K_x, force)
    in_window = t <= window_s
    errors = {
        c: rms_relative(measured[in_window, j], theory[in_window, j], steady[i_axis]) for j, c in enumerate(spec.task)
    }
    # In each coordinate's own unit (m or rad): the relative figure mixes units off the step axis.
    errors_abs = {
        c: float(np.sqrt(np.mean((measured[in_window, j] - theory[in_window, j]) ** 2)))
        for j, c in enumerate(spec.task)
    }
    result = {
        "experiment": "step-response",
        "robot": cfg.robot,
        "task": list(spec.task),
        "axis": axis,
        "q0": list(cfg.q0),
        "force": force.tolist(),
        "steady_state_theory": steady.tolist(),
        "cartesian_inertia": D_x.tolist(),
        "added_inertia": M_x.tolist(),
        "K_x": K_x.tolist(),
        "B_x": B_x.tolist(),
        "window_s": window_s,
        "onset_step": int(onset) - 1,  # the first loaded step
        "rms_error_relative": errors,
        "rms_error": errors_abs,
        "tolerance": TOL_RMS,
        "passed": bool(errors[axis] < TOL_RMS and len(t) > 0 and t[-1] >= window_s),
        "samples": len(t),
        "exit_codes": codes,
        "wall_s": time.monotonic() - wall0,
        "config": cfg.to_dict(),
        **h.stats_summary(),
    }
    return StepResponseResult("step-response", result, bool(result["passed"]), (), t, measured, theory)
