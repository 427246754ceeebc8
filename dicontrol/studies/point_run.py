"""One study point, run where a worker runs it: the experiment's own code on the point's configuration.

A lockstep point runs in the worker's process on the in-memory bus (dicontrol/launch/in_process.py),
or, ``distributed``, as real processes on a Zenoh router on loopback. What the experiment prints goes
into the point's record, not to the worker's terminal. A point that goes unstable, makes a safe stop
or raises is a result that says so, never a failed study.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import socket
import tempfile
import time
import traceback
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dicontrol.cluster.code_version import code_version, commit

# The headline metrics of each experiment, in the table's column order.
METRICS = {
    "step-response": ("rms_error",),
    "static-stiffness": ("stiffness_error",),
    "delay-margin": ("margin_measured_s", "margin_predicted_s"),
    "contact": ("force_error",),
    "realtime-hold": ("late_share", "stiffness_error"),
}
# The metrics a model predicts for each experiment (the table's METRIC_predicted columns).
PREDICTED: dict[str, tuple[str, ...]] = {
    "step-response": ("rms_error",),
    "static-stiffness": (),
    "delay-margin": (),
    "contact": (),
    "realtime-hold": (),
}
OUTPUT_KEPT = 4000  # characters of a point's printed output kept in its record (the end of it)


@dataclass(frozen=True)
class PointTask:
    """What a worker needs to run a point: its experiment and options, its key, the code version it was checked with."""

    key: str
    experiment: str
    argv: tuple[str, ...]
    code_version: str
    distributed: bool = False


@dataclass(frozen=True)
class PointResult:
    """A point's outcome, as stored (one JSON file per point) and tabled.

    Attributes:
        key: The point's key (StudyPoint.key).
        experiment: The experiment it ran.
        passed: The experiment's own acceptance.
        stable: Measured: the arm came to rest without a safe stop (None where the experiment does not say).
        metrics: The experiment's headline metrics (METRICS), SI units or fractions; None where not measured.
        predicted: What the linear model predicts of those (PREDICTED), by metric; None where it does not hold.
        growth_predicted_per_s: The linear model's growth rate with the point's delays [1/s] (None: no model).
        stable_predicted: growth_predicted_per_s < 0, or None.
        nominal_prediction: Whether the point has only fixed delays (else the prediction leaves out its jitter,
            loss, duplicates or reordering).
        error: Why the point did not finish (its exception), or None.
        wall_s: The point's wall time on its worker [s].
        worker: Host and process that ran it.
        commit: The code's git commit there ("" without a repository).
        output: The end of what the experiment printed.
    """

    key: str
    experiment: str
    passed: bool
    stable: bool | None
    metrics: dict[str, float | None]
    predicted: dict[str, float | None]
    growth_predicted_per_s: float | None
    stable_predicted: bool | None
    nominal_prediction: bool
    error: str | None
    wall_s: float
    worker: str
    commit: str
    output: str = ""

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1, default=_jsonable)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PointResult:
        return cls(**data)


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON: {type(value).__name__}")


def _finite(value: Any) -> float | None:
    return float(value) if isinstance(value, int | float) and math.isfinite(value) else None


def run_point(task: PointTask) -> PointResult:
    """Run one point; every outcome, an exception included, is a PointResult."""
    from dicontrol.studies.prediction import model_delays, predicted_growth_per_s
    from dicontrol.studies.study_file import parse_point

    worker = f"{socket.gethostname()}:{__import__('os').getpid()}"
    start = time.perf_counter()
    experiment = task.experiment
    if task.code_version != code_version():
        return PointResult(
            task.key,
            experiment,
            False,
            None,
            {},
            {},
            None,
            None,
            False,
            f"this worker runs code {code_version()}, the study was checked with {task.code_version}",
            0.0,
            worker,
            commit(),
        )
    out = io.StringIO()
    growth, delays = None, None
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            args, cfg = parse_point(experiment, task.argv)
            delays = model_delays(cfg)
            growth = predicted_growth_per_s(cfg) if experiment != "delay-margin" else None
            passed, stable, metrics, predicted = _MEASURE[experiment](args, cfg, task.distributed)
        error = None
    except Exception as exc:  # a point's failure is its row: the study goes on
        passed, stable, metrics, predicted = False, None, {}, {}
        error = f"{type(exc).__name__}: {exc}"
        out.write(traceback.format_exc())
    text = out.getvalue()
    return PointResult(
        task.key,
        experiment,
        bool(passed),
        stable,
        {m: _finite(metrics.get(m)) for m in METRICS[experiment]},
        {m: _finite(predicted.get(m)) for m in PREDICTED[experiment]},
        growth,
        None if growth is None else bool(growth < 0),
        bool(delays is not None and delays.nominal),
        error,
        time.perf_counter() - start,
        worker,
        commit(),
        text[-OUTPUT_KEPT:],
    )


def _step_response(args: Any, cfg: Any, distributed: bool) -> tuple[bool, bool | None, dict[str, Any], dict]:
    from dicontrol.experiments.step_response import measure_step_response
    from dicontrol.studies.prediction import predicted_rms_error

    with tempfile.TemporaryDirectory(prefix="dic-point-") as tmp:
        r = measure_step_response(cfg, Path(tmp), axis=args.axis, in_process=not distributed)
    axis = r.fields["task"].index(args.axis)
    return (
        r.passed,
        response_stable(r.t, r.measured[:, axis], r.theory[:, axis], r.fields),
        {"rms_error": r.rms_error},
        {"rms_error": predicted_rms_error(cfg, r.fields)},
    )


def response_stable(t: np.ndarray, measured: np.ndarray, theory: np.ndarray, fields: Mapping[str, Any]) -> bool:
    """Whether a step response stayed bounded: no safe stop, every sample finite, and over the record's last
    0.5 s (t [s]; measured and theory along the step's axis, shape (n,)) within one steady state of eq. 24's
    response. A record of 2.5 s shows an arm that runs away or oscillates ever wider; it does not show a mode
    that grows by a few percent in that time (tried on planar3r against the linear model: neither the error's
    envelope over the record nor over its last second tracks growth rates under about 1/s). The delay margin
    experiment measures stability itself."""
    if fields.get("safe_stop") is not None or not np.all(np.isfinite(measured)):
        return False
    steady = abs(fields["steady_state_theory"][fields["task"].index(fields["axis"])])
    late = t >= t[-1] - 0.5
    return bool(late.any() and np.max(np.abs(measured[late] - theory[late])) < steady)


def _static_stiffness(args: Any, cfg: Any, distributed: bool) -> tuple[bool, bool | None, dict[str, Any], dict]:
    from dicontrol.experiments.static_stiffness import measure_static_stiffness

    with tempfile.TemporaryDirectory(prefix="dic-point-") as tmp:
        r = measure_static_stiffness(
            cfg, Path(tmp), modes=(cfg.decoupler,), coordinates=args.coordinates, in_process=not distributed
        )
    fit = r["with_decoupler" if cfg.decoupler else "without_decoupler"]
    error = fit["error_vs_desired"]
    return bool(r["passed"]), bool(r["all_settled"] and r.get("safe_stop") is None), {"stiffness_error": error}, {}


def _delay_margin(args: Any, cfg: Any, distributed: bool) -> tuple[bool, bool | None, dict[str, Any], dict]:
    from dicontrol.experiments.delay_margin import margin_verdict, run_delay_margin

    if distributed:
        raise ValueError("the delay-margin experiment runs in process only (its sweep is of lockstep runs)")
    with tempfile.TemporaryDirectory(prefix="dic-point-") as tmp:
        r = run_delay_margin(cfg, Path(tmp), args.link, max_delay_s=args.max_delay)
    failures, _ = margin_verdict({args.link: r})
    return (
        not failures,
        None,
        {"margin_measured_s": r["measured_margin_s"], "margin_predicted_s": r["predicted_margin_s"]},
        {},
    )


def _contact(args: Any, cfg: Any, distributed: bool) -> tuple[bool, bool | None, dict[str, Any], dict]:
    """force_error: the steady contact force with the decoupler against its theory, (measured - predicted) /
    predicted."""
    from dicontrol.experiments.contact import run_contact
    from dicontrol.experiments.harness import in_process_runs

    with (
        tempfile.TemporaryDirectory(prefix="dic-point-") as tmp,
        contextlib.nullcontext() if distributed else in_process_runs(),
    ):
        r = run_contact(
            cfg,
            Path(tmp),
            depth=args.depth,
            gap=args.gap,
            margins=not args.no_margin,
            max_delay_s=args.max_delay,
            approach_s=args.approach,
        )
    return bool(r["passed"]), r.get("safe_stop") is None, {"force_error": r["decoupler"]["relative_error"]}, {}


def _realtime_hold(args: Any, cfg: Any, distributed: bool) -> tuple[bool, bool | None, dict[str, Any], dict]:
    """Always over real processes, in real time (the study runs such points one at a time, on every core)."""
    from dicontrol.experiments.realtime_hold import measure_realtime_hold

    with tempfile.TemporaryDirectory(prefix="dic-point-") as tmp:
        r = measure_realtime_hold(cfg, Path(tmp), duration_s=args.duration, pushes=args.pushes, axis=args.axis)
    return r.passed, r.safe_stop is None, {"late_share": r.late_share, "stiffness_error": r.stiffness_error}, {}


_MEASURE = {
    "step-response": _step_response,
    "static-stiffness": _static_stiffness,
    "delay-margin": _delay_margin,
    "contact": _contact,
    "realtime-hold": _realtime_hold,
}
