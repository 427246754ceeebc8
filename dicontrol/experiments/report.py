"""`dic report`: the paper's experiments on every robot given, as one Markdown report."""

from __future__ import annotations

import contextlib
import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from coupler.impedance import cartesian_inertia
from coupler.path import SHAPES as PATH_SHAPES
from dicontrol.common.errors import ConfigError
from dicontrol.config.command_defaults import REALTIME_S, REPORT_OUT
from dicontrol.config.system_config import PD_LOOPS, SystemConfig
from dicontrol.experiments.arm_picture import render_arm
from dicontrol.experiments.contact import APPROACH_S as CONTACT_APPROACH_S
from dicontrol.experiments.contact import WINDOW_S as CONTACT_WINDOW_S
from dicontrol.experiments.contact import run_contact
from dicontrol.experiments.delay_margin import RUN_S as MARGIN_RUN_S
from dicontrol.experiments.delay_margin import run_delay_margin
from dicontrol.experiments.figures import unit_of
from dicontrol.experiments.harness import in_process_runs, progress
from dicontrol.experiments.large_displacement import DISPLACEMENTS, row_note, run_large_displacement
from dicontrol.experiments.path_following import run_path
from dicontrol.experiments.report_verify import VERIFIABLE, ReportVerification, StepCheck, differing, draw_steps
from dicontrol.experiments.result import fields_of
from dicontrol.experiments.splits import realtime_cost, split_lockstep, split_row, write_splits
from dicontrol.experiments.splits import table as splits_table
from dicontrol.experiments.static_stiffness import PROBE_MAGNITUDES, run_static_stiffness
from dicontrol.experiments.step_response import WINDOW_S as STEP_WINDOW_S
from dicontrol.experiments.step_response import run_step_response
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import REPORT_ROBOTS, get_robot
from orchestrator.posture import optimize_posture
from orchestrator.resolve import resolve_config

# The report's typical impairment of the peer links (issue: 10 ms +- 5 ms with 5 % loss).
TYPICAL_IMPAIRMENT = "angle:delay=10ms,jitter=5ms,loss=5%"


@dataclass(frozen=True)
class ReportSize:
    """How many points the report's experiments take and how long they run.

    ``FULL`` is the report. ``QUICK`` runs the same experiments on the same path, smaller, so that the suite
    can run `dic report` as a user does (`--quick`); its numbers are not the report's, and its page says so.

    Attributes:
        name: What run.json and the page call it.
        probe_magnitudes: Each probed coordinate's static loads, in units of the probe force.
        step_window_s: The step responses' window [s] (the RMS is taken over it).
        large_displacements: The large-displacement experiment's targets [m] or [rad].
        margin_run_s: Simulated seconds per delay of the delay-margin bisection [s].
        contact_window_s: Simulated seconds recorded in each contact phase [s].
        contact_approach_s: The contact's approach, inside its window [s].
        realtime_s: Wall seconds of each split's real-time run [s].
        path_start_s: When the paths start moving [s] (None: the arm's configured ``path_start_s``).
        path_period_s: How long each path takes [s] (None: the arm's configured ``path_period_s``).
    """

    name: str = "full"
    probe_magnitudes: tuple[float, ...] = PROBE_MAGNITUDES
    step_window_s: float = STEP_WINDOW_S
    large_displacements: tuple[float, ...] = DISPLACEMENTS
    margin_run_s: float = MARGIN_RUN_S
    contact_window_s: float = CONTACT_WINDOW_S
    contact_approach_s: float = CONTACT_APPROACH_S
    realtime_s: float = REALTIME_S
    path_start_s: float | None = None
    path_period_s: float | None = None


FULL = ReportSize()
QUICK = ReportSize(
    "quick",
    probe_magnitudes=(1.0,),
    step_window_s=1.0,
    large_displacements=(0.003, 0.03),
    margin_run_s=2.0,
    contact_window_s=1.0,
    contact_approach_s=0.5,
    realtime_s=3.0,
    path_start_s=1.0,
    path_period_s=2.0,
)
SIZES = {size.name: size for size in (FULL, QUICK)}


def shaping_inertia(robot: str, q0: tuple[float, ...]) -> tuple[float, ...]:
    """The report's inertia-shaping case: M_x = diag of the arm's own task inertia at q0 (doubles it)."""
    model = ArmModel(get_robot(robot))
    q = np.array(q0)
    return tuple(float(v) for v in np.diag(cartesian_inertia(model.task_jacobian(q), model.mass_matrix(q))))


def _reusable(sub: Path, key: dict[str, Any], reuse: bool) -> dict[str, Any] | None:
    """The results an earlier report left in ``sub`` for the same inputs, if ``reuse`` and they are there."""
    marker, saved = sub / "report_input.json", sub / "report_result.json"
    if reuse and marker.exists() and saved.exists() and json.loads(marker.read_text()) == key:
        progress(f"  reusing {saved}: an earlier run with the same configuration")
        return dict(json.loads(saved.read_text()))
    return None


def _run_cached(
    sub: Path, cfg: SystemConfig, reuse: bool, run: Callable[..., Mapping[str, Any]], **kwargs: Any
) -> dict[str, Any]:
    """run(cfg, sub, **kwargs), or its saved results when ``reuse`` finds the same inputs there."""
    key = {"config": cfg.to_dict(), "kwargs": kwargs, "experiment": run.__name__}
    cached = _reusable(sub, key, reuse)
    if cached is not None:
        return cached
    result = fields_of(run(cfg, sub, **kwargs))
    (sub / "report_result.json").write_text(json.dumps(result, default=_jsonable))
    (sub / "report_input.json").write_text(json.dumps(key))
    return result


@dataclass(frozen=True)
class ReportStep:
    """One experiment of the report: ``run(cfg, folder, **kwargs)``, its results filed under ``key``.

    Attributes:
        arm: The arm's folder and section (its name).
        key: Where render_report reads the results.
        title: What the progress line calls it.
        sub: Its folder, under the arm's.
        realtime: Whether it runs in real time: then alone, after every lockstep step, on cores of its own.
    """

    arm: str
    key: str
    title: str
    sub: str
    run: Callable[..., Mapping[str, Any]]
    cfg: SystemConfig
    kwargs: dict[str, Any] = field(default_factory=dict)
    realtime: bool = False


@dataclass(frozen=True)
class ReportOutcome:
    """The report written, and what its verification over real processes found (None: not asked)."""

    path: Path
    verification: ReportVerification | None

    @property
    def passed(self) -> bool:
        return self.verification is None or self.verification.passed

    def summary(self) -> str:
        return str(self.path) + ("" if self.verification is None else "\n" + self.verification.summary())


def run_report(
    robots: list[str] | tuple[str, ...] = REPORT_ROBOTS,
    out_dir: Path = Path(REPORT_OUT),
    reuse: bool = False,
    jobs: int | None = None,
    cluster: str | None = None,
    verify_distributed: int = 0,
    size: ReportSize = FULL,
) -> ReportOutcome:
    """Run every experiment for each robot with its defaults; write out_dir/report.md.

    The lockstep experiments run in process on a Dask cluster (a local one of ``jobs`` workers, or the one
    at ``cluster``, whose workers must share this folder), each writing its own folder; then
    ``verify_distributed`` of them, drawn at random, run again over real processes on the same cluster
    (under out_dir/verify/) and are compared with their in-process run (dicontrol/experiments/report_verify.py);
    the real-time measurements run last, one at a time, here. With ``reuse``, an experiment whose results an
    earlier report left in out_dir for the same configuration is not run again (the code may have changed since).
    ``size``: how many points and how long (QUICK: the suite's smaller run of the same path).
    """
    from dicontrol.cluster.code_version import code_version, commit
    from dicontrol.cluster.engine import run_on_cluster

    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    folders: dict[str, str] = {}  # an arm's name (its folder and section) -> how it was named (a settings file's path)
    for robot in robots:
        name = get_robot(robot).name
        if name in folders:
            raise ConfigError(f"the report's arms {folders[name]!r} and {robot!r} are both named {name!r}: rename one")
        folders[name] = robot
    results: dict[str, dict[str, Any]] = {name: {} for name in folders}
    steps: list[ReportStep] = []
    for name, robot in folders.items():
        progress(f"report {name}: the picture and the optimized postures")
        results[name].update(_here(robot, out_dir / name))
        steps += report_steps(robot, name, results[name].get("posture"), size)
    lockstep = [s for s in steps if not s.realtime]
    total = len(steps)
    timings: list[dict[str, Any]] = []  # each step's own wall time, for run.json

    def filed(step: ReportStep, timed: tuple[dict[str, Any], float]) -> None:
        results[step.arm][step.key], wall_s = timed
        timings.append({"arm": step.arm, "key": step.key, "wall_s": round(wall_s, 2)})
        progress(
            f"report [{len(timings)}/{total}] {step.arm}: {step.title} in {wall_s:.0f} s "
            f"({time.monotonic() - t0:.0f} s so far)"
        )

    run_on_cluster(
        timed_report_step,
        [(s, out_dir, reuse) for s in lockstep],
        list(folders.values()),
        lambda item, timed: filed(item[0], timed),
        jobs=jobs,
        cluster=cluster,
        priorities=[expected_cost(s) for s in lockstep],
    )
    phases = {"lockstep_s": time.monotonic() - t0}
    verification = None
    if verify_distributed > 0:
        verification = _verify(lockstep, results, out_dir, verify_distributed, list(folders.values()), jobs, cluster)
        progress(verification.summary())
    phases["verification_s"] = time.monotonic() - t0 - phases["lockstep_s"]
    for step in (s for s in steps if s.realtime):
        filed(step, timed_report_step((step, out_dir, reuse), in_process=False))
    phases["realtime_s"] = time.monotonic() - t0 - phases["lockstep_s"] - phases["verification_s"]
    for name, robot in folders.items():
        r = results[name]
        r["lockstep_runs"] = "in process"
        own = resolve_config(robot).pd_loop
        r[f"splits_{own}"] = own_split_row(r)
        rows = {
            split: {**r.pop(f"splits_{split}"), "realtime": r.pop(f"splits_{split}_realtime")} for split in PD_LOOPS
        }
        r["splits"] = write_splits(resolve_config(robot), out_dir / name / "splits", rows)
    (out_dir / "report.json").write_text(json.dumps(results, indent=2, default=_jsonable))
    (out_dir / "run.json").write_text(
        json.dumps(
            {
                "commit": commit(),
                "code_version": code_version(),
                "robots": list(folders),
                "wall_s": time.monotonic() - t0,
                "jobs": jobs,
                "cluster": cluster,
                "size": size.name,
                "verification": None if verification is None else verification.to_dict(),
                "phases": {k: round(v, 1) for k, v in phases.items()},
                "steps": timings,
            },
            indent=2,
        )
    )
    path = out_dir / "report.md"
    path.write_text(render_report(results, verification, size))
    progress(f"report written to {path} ({time.monotonic() - t0:.0f} s)")
    return ReportOutcome(path, verification)


def _verify(
    lockstep: list[ReportStep],
    results: dict[str, dict[str, Any]],
    out_dir: Path,
    k: int,
    robots: list[str],
    jobs: int | None,
    cluster: str | None,
) -> ReportVerification:
    """``k`` of the lockstep experiments drawn at random, run again over real processes, compared."""
    from dicontrol.cluster.engine import run_on_cluster

    by_id = {(s.arm, s.key): s for s in lockstep if s.run.__name__ in VERIFIABLE}
    chosen, seed = draw_steps(list(by_id), k)
    steps = [by_id[c] for c in chosen]
    progress(
        f"report: {len(steps)} experiments again over real processes, to compare: "
        + ", ".join(f"{s.arm} {s.title}" for s in steps)
    )
    again: dict[tuple[str, str], dict[str, Any] | str] = {}

    def filed(item: tuple[ReportStep, Path], result: dict[str, Any] | str) -> None:
        again[(item[0].arm, item[0].key)] = result

    run_on_cluster(
        run_distributed_step,
        [(s, out_dir / "verify") for s in steps],
        robots,
        filed,
        jobs=jobs,
        cluster=cluster,
        priorities=[expected_cost(s) for s in steps],
    )
    checks = []
    for s in steps:
        got = again.get((s.arm, s.key), "it did not run")
        error = got if isinstance(got, str) else None
        differs = () if isinstance(got, str) else differing(results[s.arm][s.key], got)
        checks.append(StepCheck(s.arm, s.key, s.title, differs, error))
    return ReportVerification(k, seed, tuple(checks))


def run_distributed_step(item: tuple[ReportStep, Path]) -> dict[str, Any] | str:
    """One lockstep step of the report over real processes, in ``folder/ARM/SUB``: its results, or why it failed."""
    step, folder = item
    try:
        return run_report_step((step, folder, False), in_process=False)
    except Exception as exc:  # the check says so; the report goes on
        return f"{type(exc).__name__}: {exc}"


# Rough relative CPU of the report's experiments per joint, read off the progress lines of the report run on
# 271379c (the static-stiffness runs took longest, then the splits' lockstep parts, the contact and the large
# displacement; a step response least), not measured one by one: only their order matters here.
_COST = {
    "static": 6,
    "static_optimized": 6,
    "static_nullspace": 6,
    "splits_agent": 5,
    "splits_drive": 4,
    "contact": 4,
    "large": 3,
    "path_line": 2,
    "path_circle": 2,
    "margin_angle": 2,
    "margin_local": 2,
}


def expected_cost(step: ReportStep) -> int:
    """A step's expected CPU, in units of a step response per joint: the cluster starts the longest first."""
    return _COST.get(step.key, 1) * len(step.cfg.q0)


def timed_report_step(item: tuple[ReportStep, Path, bool], in_process: bool = True) -> tuple[dict[str, Any], float]:
    """run_report_step(item) and the wall seconds it took where it ran [s]."""
    start = time.monotonic()
    result = run_report_step(item, in_process)
    return result, time.monotonic() - start


def run_report_step(item: tuple[ReportStep, Path, bool], in_process: bool = True) -> dict[str, Any]:
    """One step of the report in its folder (in this process where it is lockstep), what it prints kept in
    the folder's ``output.log``; its results (or the saved ones, with ``reuse``, for the same inputs)."""
    step, out_dir, reuse = item
    sub = out_dir / step.arm / step.sub
    sub.mkdir(parents=True, exist_ok=True)
    with open(sub / "output.log", "w") as log, contextlib.redirect_stdout(log), contextlib.redirect_stderr(log):
        with in_process_runs() if in_process else contextlib.nullcontext():
            return _run_cached(sub, step.cfg, reuse, step.run, **step.kwargs)


def _here(robot: str, base: Path) -> dict[str, Any]:
    """What the report computes in its own process: the arm's picture, and its postures (a redundant arm)."""
    r: dict[str, Any] = {}
    base.mkdir(parents=True, exist_ok=True)
    picture, how = render_arm(robot, base / "arm.png")
    r["picture"] = {
        "file": None if picture is None else f"{base.name}/arm.png",
        "backend": how if picture else None,
        "reason": None if picture else how,
    }
    if get_robot(robot).extra is not None:
        cfg = resolve_config(robot)
        r["posture"] = _postures(robot, cfg.q0, cfg.stiffness)
    return r


def own_split_row(r: Mapping[str, Any]) -> dict[str, Any]:
    """The splits row of the split the report's experiments ran with (the arm's default), from their results:
    split_lockstep on it would run the same static stiffness (its first, decoupled, half), step responses and
    delay margins again, with the same configuration and sizes, and so measure the same numbers."""
    return split_row(r["static"], r["step"], r["step_soh"], {"angle": r["margin_angle"], "local": r["margin_local"]})


def _lockstep_split(cfg: SystemConfig, folder: Path, split: str, **sized: Any) -> dict[str, Any]:
    """The splits experiment's lockstep part for ``split``, in ``folder`` = the experiment's folder / split
    (``sized``: split_lockstep's probes, window and run length, where the report is not the full one)."""
    return split_lockstep(cfg, folder.parent, split, **sized)


def _realtime_split(cfg: SystemConfig, folder: Path, split: str, realtime_s: float = REALTIME_S) -> dict[str, Any]:
    """Its real-time part, ``realtime_s`` wall seconds, in ``folder`` = the experiment's folder / split / realtime."""
    return realtime_cost(replace(cfg, pd_loop=split, mode="lockstep"), folder, realtime_s)


def report_steps(robot: str, name: str, posture: dict[str, Any] | None, size: ReportSize = FULL) -> list[ReportStep]:
    """Every experiment of the report on one robot (``posture``: its optimized postures, a redundant arm), of
    ``size``."""
    from dicontrol.config.impairments import parse_rule

    cfg = resolve_config(robot)
    impaired = replace(cfg, impairments=(parse_rule(TYPICAL_IMPAIRMENT).to_dict(),), seed=1)
    # What a size other than the full one changes, by experiment (the full report keeps each one's defaults,
    # and with them the keys under which --reuse finds an earlier run's results).
    sized: dict[Callable[..., Any], dict[str, Any]] = (
        {}
        if size == FULL
        else {
            run_static_stiffness: {"magnitudes": size.probe_magnitudes},
            run_step_response: {"window_s": size.step_window_s},
            run_large_displacement: {"displacements": size.large_displacements},
            run_delay_margin: {"run_s": size.margin_run_s},
            run_contact: {
                "window_s": size.contact_window_s,
                "approach_s": size.contact_approach_s,
                "margin_run_s": size.margin_run_s,
            },
            _realtime_split: {"realtime_s": size.realtime_s},
            _lockstep_split: {
                "magnitudes": size.probe_magnitudes,
                "window_s": size.step_window_s,
                "run_s": size.margin_run_s,
            },
        }
    )

    def step(
        key: str,
        title: str,
        sub: str,
        run: Callable[..., Mapping[str, Any]],
        run_cfg: SystemConfig,
        realtime: bool = False,
        **kwargs: Any,
    ) -> ReportStep:
        return ReportStep(name, key, title, sub, run, run_cfg, {**kwargs, **sized.get(run, {})}, realtime)

    path_cfg = replace(
        cfg,
        path_start_s=cfg.path_start_s if size.path_start_s is None else size.path_start_s,
        path_period_s=cfg.path_period_s if size.path_period_s is None else size.path_period_s,
    )
    steps = [
        step("static", "static-stiffness", "static-stiffness", run_static_stiffness, cfg),
        step("step", "step-response", "step-response", run_step_response, cfg),
        step(
            "step_foh",
            "step-response with peer extrapolation",
            "step-response-extrapolated",
            run_step_response,
            replace(cfg, peer_hold="first"),
        ),
        step(
            "step_soh",
            "step-response with second-order peer extrapolation",
            "step-response-second-order",
            run_step_response,
            replace(cfg, peer_hold="second"),
        ),
        step(
            "step_inertia",
            "step-response with inertia shaping",
            "step-response-inertia",
            run_step_response,
            resolve_config(robot, inertia=shaping_inertia(robot, cfg.q0)),
        ),
        step("large", "large-displacement", "large-displacement", run_large_displacement, cfg),
        *(
            step(f"path_{shape}", f"path ({shape})", f"path-{shape}", run_path, path_cfg, shape=shape)
            for shape in PATH_SHAPES
        ),
        *(
            step(
                f"margin_{link}",
                f"delay margin of the {'peer' if link == 'angle' else 'local'} links",
                f"delay-margin-{link}",
                run_delay_margin,
                cfg,
                link=link,
            )
            for link in ("angle", "local")
        ),
        step(
            "step_impaired",
            "step-response under a typical impairment",
            "step-response-impaired",
            run_step_response,
            impaired,
        ),
        step(
            "step_impaired_soh",
            "step-response under it, second-order hold",
            "step-response-impaired-second-order",
            run_step_response,
            replace(impaired, peer_hold="second"),
        ),
        *(
            step(
                f"splits_{split}",
                f"both splits: --pd-loop {split}, lockstep",
                f"splits/{split}",
                _lockstep_split,
                cfg,
                split=split,
            )
            for split in PD_LOOPS
            if split != cfg.pd_loop  # that split's row is the report's own experiments' (own_split_row)
        ),
        *(
            step(
                f"splits_{split}_realtime",
                f"both splits: --pd-loop {split}, real time",
                f"splits/{split}/realtime",
                _realtime_split,
                cfg,
                realtime=True,
                split=split,
            )
            for split in PD_LOOPS
        ),
        step("contact", "contact", "contact", run_contact, cfg),
    ]
    if posture is not None:
        q_opt = tuple(float(v) for v in posture["pd-error"]["q_after"])
        steps += [
            step(
                "static_optimized",
                "static-stiffness at the optimized posture",
                "static-stiffness-optimized",
                run_static_stiffness,
                resolve_config(robot, q0=q_opt),
            ),
            step(
                "static_nullspace",
                "static-stiffness with the nullspace hold",
                "static-stiffness-nullspace",
                run_static_stiffness,
                resolve_config(robot, redundancy="nullspace"),
            ),
        ]
    return steps


def _postures(robot: str, q0: tuple[float, ...], stiffness: tuple[float, ...]) -> dict[str, Any]:
    model = ArmModel(get_robot(robot))
    return {
        obj: optimize_posture(model, np.array(q0), stiffness, objective=obj)._asdict()
        for obj in ("pd-error", "coupling")
    }


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.floating | np.bool_):
        return obj.item()
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def _pd_only(static: dict[str, Any]) -> float:
    """The PD-only prediction's error as the static experiment judges it (compliance when recorded)."""
    w = static["without_decoupler"]
    return float(w.get("compliance_error_vs_pd_only_prediction", w["error_vs_pd_only_prediction"]))


def _step_cell(st: dict[str, Any]) -> str:
    return _pct(st["rms_error_relative"][st["axis"]])


def _matrix(K: Any) -> str:
    return np.array2string(np.array(K), precision=2, suppress_small=True, max_line_width=140)


def render_report(
    results: dict[str, dict[str, Any]], verification: ReportVerification | None = None, size: ReportSize = FULL
) -> str:
    """The Markdown report from the experiments' results (figures linked by relative path), run at ``size``."""
    in_process = all(r.get("lockstep_runs") == "in process" for r in results.values())
    where = (
        "the lockstep experiments with the real parts (one per joint, the orchestrator, the MuJoCo plant) in "
        "one process on the in-memory bus, each in a worker of a Dask cluster; the real-time measurements over "
        "real processes on a Zenoh router, one at a time"
        if in_process
        else "on the distributed system (one process per joint over Zenoh, MuJoCo plant)"
    )
    out = [
        "# Decentralized impedance control: the paper's experiments, measured",
        "",
        f"Every number below was measured by `dic report`, {where}. Theory is set beside them where the paper "
        "gives one. This project's targets (the paper states no number): the step response's RMS over 2 s "
        "below 3 % of the steady state; the static stiffness within 1 % with the decoupler, the compliance "
        "within 2 % of the PD-only prediction without.",
        "",
        *(
            []
            if size == FULL
            else [
                f"**This is a {size.name} run** (`dic report --quick`): the same experiments with fewer probes and "
                "shorter runs, to check that the report runs. Its numbers are not the report's.",
                "",
            ]
        ),
        "## Summary",
        "",
        "| robot | K_eff vs K_x, with decoupler | without (vs K_x) | without vs PD-only prediction "
        "| step RMS vs eq. 24 (held / first / second-order extrapolation) | with inertia shaping (held) "
        "| K_eff at largest load, uncorrected / eq. 41 |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for robot, r in results.items():
        s, st, sf, lg = r["static"], r["step"], r["step_foh"], r["large"]
        biggest = max(row["displacement_target"] for row in lg["rows"])
        un = next(x for x in lg["rows"] if not x["correction"] and x["displacement_target"] == biggest)
        co = next(x for x in lg["rows"] if x["correction"] and x["displacement_target"] == biggest)
        shaped = _step_cell(r["step_inertia"]) if "step_inertia" in r else "-"
        second = f" / {_step_cell(r['step_soh'])}" if "step_soh" in r else ""
        out.append(
            f"| {robot} | {_pct(s['with_decoupler']['error_vs_desired'])} "
            f"| {_pct(s['without_decoupler']['error_vs_desired'])} "
            f"| {_pct(_pd_only(s))} "
            f"| {_step_cell(st)} / {_step_cell(sf)}{second} | {shaped} "
            f"| {_pct(un['error'])}{row_note(un)} / {_pct(co['error'])}{row_note(co)} at {biggest:g} |"
        )
    out.append("")
    if verification is not None:
        out += _verification_section(verification)
    for robot, r in results.items():
        out += _robot_section(robot, r)
    return "\n".join(out) + "\n"


def _verification_section(v: ReportVerification) -> list[str]:
    same = sum(c.equal for c in v.checks)
    out = [
        "## Verified over real processes",
        "",
        f"{len(v.checks)} lockstep experiments drawn at random (seed {v.seed}) ran again as real processes on a "
        f"Zenoh router (folder `verify/`): {same} gave every result the same, bit for bit (the wall clock's and "
        "the processes' fields left out).",
        "",
        "| robot | experiment | same bit for bit |",
        "| --- | --- | --- |",
    ]
    for c in v.checks:
        verdict = "yes" if c.equal else "NO: " + (c.error or ", ".join(f"`{d}`" for d in c.differs[:6]))
        out.append(f"| {c.arm} | {c.title} | {verdict} |")
    return [*out, ""]


def _robot_section(robot: str, r: dict[str, Any]) -> list[str]:
    s = r["static"]
    pic = r.get("picture") or {}
    if pic.get("file"):
        picture = [
            f"![{robot} at its start posture]({pic['file']})",
            "",
            f"*{robot} at its start posture (MuJoCo's offscreen renderer, {pic['backend'].upper()}).*",
            "",
        ]
    else:
        picture = [
            f"*No picture of {robot}: this machine has no OpenGL backend for MuJoCo's offscreen renderer "
            f"({pic.get('reason', 'not tried')}). Debian's libegl1 and libgl1-mesa-dri, or libosmesa6, "
            "provide one.*",
            "",
        ]
    out = [
        f"## {robot}",
        "",
        *picture,
        f"q0 = {s['q0']}, task {', '.join(s.get('task_all', s['task']))}; loaded and fitted: {', '.join(s['task'])}.",
        "",
        "### Static stiffness (figs. 4-5)",
        "",
        f"![force against displacement]({robot}/static-stiffness/force_displacement.png)",
        "",
    ]
    m = len(s["task"])
    if m <= 3:
        out += [
            "| | desired | with decoupler | without decoupler | PD-only prediction |",
            "| --- | --- | --- | --- | --- |",
        ]
        for i in range(m):
            for j in range(m):
                out.append(
                    f"| K[{s['task'][i]},{s['task'][j]}] | {s['K_desired'][i][j]:.2f} "
                    f"| {s['with_decoupler']['K_eff'][i][j]:.2f} | {s['without_decoupler']['K_eff'][i][j]:.2f} "
                    f"| {s['K_pd_only_prediction'][i][j]:.2f} |"
                )
    else:
        for label, K in (
            ("desired", s["K_desired"]),
            ("with decoupler", s["with_decoupler"]["K_eff"]),
            ("without decoupler", s["without_decoupler"]["K_eff"]),
            ("PD-only prediction", s["K_pd_only_prediction"]),
        ):
            out += [f"{label} (order {', '.join(s['task'])}):", "", "```", _matrix(K), "```", ""]
    out += [
        "",
        f"Errors: with decoupler {_pct(s['with_decoupler']['error_vs_desired'])} from K_x; without, "
        f"{_pct(s['without_decoupler']['error_vs_desired'])} from K_x and {_pct(_pd_only(s))} (compliance) / "
        f"{_pct(s['without_decoupler']['error_vs_pd_only_prediction'])} (stiffness) from the PD-only "
        "prediction.",
        "",
        "### Step response against eq. 24 (figs. 6-7)",
        "",
    ]
    cases = [
        ("step", "decoupler holding peer data (the paper)", "step-response"),
        ("step_foh", "decoupler extrapolating peer angles with their velocity", "step-response-extrapolated"),
        (
            "step_soh",
            "decoupler extrapolating peer angles and velocities with their acceleration",
            "step-response-second-order",
        ),
        (
            "step_inertia",
            "inertia shaping, M_x = diag of the arm's task inertia (held decoupler)",
            "step-response-inertia",
        ),
    ]
    for key, label, sub in cases:
        if key not in r:
            continue
        st = r[key]
        others = ", ".join(
            f"{c}: {1e3 * e:.3f} {unit_of(c, milli=True)}" for c, e in st["rms_error"].items() if c != st["axis"]
        )
        out += [
            f"{label}: RMS difference over {st['window_s']:g} s along {st['axis']} "
            f"{_pct(st['rms_error_relative'][st['axis']])} of the steady state "
            f"(bound {_pct(st['tolerance'])}: {'met' if st['passed'] else 'not met'}); "
            f"coupling into the other coordinates, RMS against theory: {others}.",
            "",
            f"![step response]({robot}/{sub}/step_response.png)",
            "",
        ]
    lg = r["large"]
    out += [
        "### Large displacements (section 4)",
        "",
        f"![stiffness against displacement]({robot}/large-displacement/large_displacement.png)",
        "",
        "| target displacement | K_eff uncorrected | eq. 39 | K_eff with eq. 41 |",
        "| --- | --- | --- | --- |",
    ]
    for d in sorted({row["displacement_target"] for row in lg["rows"]}):
        un = next(x for x in lg["rows"] if not x["correction"] and x["displacement_target"] == d)
        co = next(x for x in lg["rows"] if x["correction"] and x["displacement_target"] == d)
        out.append(
            f"| {d:g} | {un['K_eff']:.1f} ({_pct(un['error'])}){row_note(un)} | {un['K_eq39']:.1f} "
            f"| {co['K_eff']:.1f} ({_pct(co['error'])}){row_note(co)} |"
        )
    for sk in lg.get("skipped", []):
        out.append(
            f"| {sk['displacement_target']:g} | not run: joint {sk['joint']} would need "
            f"{100 * sk['torque_share']:.0f} % of its torque limit | | |"
        )
    out.append("")
    paths = [(shape, r[f"path_{shape}"]) for shape in PATH_SHAPES if f"path_{shape}" in r]
    if paths:
        out += [
            "### Gain scheduling along a motion",
            "",
            "| path | tracking RMS / max | K_x error along it, with decoupler (mean / max) "
            "| without: K_x range | without vs PD-only prediction (mean / max) |",
            "| --- | --- | --- | --- | --- |",
        ]
        for shape, p in paths:
            w, wo = p["with_decoupler_K_x_rel_error"], p["without_decoupler_vs_prediction_rel_error"]
            lo, hi = p["without_decoupler_K_x_range"]
            out.append(
                f"| {shape}, {100 * p['amplitude_m']:g} cm in {p['period_s']:g} s "
                f"| {1e3 * p['tracking_rms_m']:.1f} / {1e3 * p['tracking_max_m']:.1f} mm "
                f"| {_pct(w['mean'])} / {_pct(w['max'])} | {lo:.0f} to {hi:.0f} "
                f"| {_pct(wo['mean'])} / {_pct(wo['max'])} |"
            )
        out.append("")
        out += [f"![{shape}]({robot}/path-{shape}/path.png)" for shape, _ in paths] + [""]
    out += _robustness_section(robot, r)
    if "posture" in r:
        out += _redundancy_section(r)
    out += _splits_section(robot, r)
    out += _contact_section(robot, r)
    return out


def _contact_section(robot: str, r: dict[str, Any]) -> list[str]:
    """The arm pressed into a surface: the force and the contact's delay margins, each beside its theory."""
    if "contact" not in r:
        return []
    c = r["contact"]
    out = [
        "### Contact: pressing a surface",
        "",
        f"`{c['surface']}`, the equilibrium {1e3 * c['depth_m']:g} mm behind it (docs/theory.md, contact). The "
        "force is the plant's ground truth in steady state; the estimate, the joints' torque sensors' "
        "(J^-T tau_ext); the theory, k_n k_w / (k_n + k_w) depth with k_n the arm's stiffness along the "
        "normal.",
        "",
        "| | measured | predicted | difference | estimated | settled in |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for key, label in (("decoupler", "with the decoupler"), ("pd_only", "PD loops alone")):
        p = c[key]
        est = "-" if p.get("force_estimated_n") is None else f"{p['force_estimated_n']:.3f} N"
        settle = "-" if p.get("settle_s") is None else f"{p['settle_s']:.2f} s"
        out.append(
            f"| {label} | {p['force_measured_n']:.3f} N | {p['force_predicted_n']:.3f} N "
            f"| {_pct(p['relative_error'])} | {est} | {settle} |"
        )
    a = c["decoupler"]
    if a.get("touch_s") is not None:
        out += [
            "",
            f"The approach: touched {a['touch_s']:.2f} s after the pose request, peak force "
            f"{a['peak_over_steady']:.2f} times the steady one, {a['bounces']} bounces.",
        ]
    if c.get("margins"):
        out += [
            "",
            "The contact's delay margin (the pressed arm, linearized with the surface at the tip):",
            "",
            "| links | predicted | measured |",
            "| --- | --- | --- |",
        ]
        for m in c["margins"]:
            name = "peer angles (decoupler)" if m["link"] == "angle" else "own sense and cmd (PD and torque loops)"
            out.append(f"| {name} | {_ms(m['predicted_s'])} | {_ms(m['measured_s'])} |")
        out += ["", *[f"![contact margin, {m['link']}]({robot}/contact/margin_{m['link']}.png)" for m in c["margins"]]]
    out += ["", f"![contact force]({robot}/contact/contact.png)", ""]
    return out


def _splits_section(robot: str, r: dict[str, Any]) -> list[str]:
    """Both splits side by side: each joint's PD loop in its agent's process, or in its drive."""
    if "splits" not in r:
        return []
    return [
        "### Where each joint's loop runs: `--pd-loop agent` or `drive`",
        "",
        "With `agent` every control step is a round trip plant → agent → plant over Zenoh; with `drive` "
        "(the paper's split) each joint's PD and torque loops run in its drive, in the plant's process, and "
        "the agent sends set-point, gains and feed-forward once a decoupler period. Stiffness, step and "
        "margins in lockstep; the late share and CPU in real time at rest (docs/theory.md says why the "
        "margins differ).",
        "",
        splits_table(r["splits"]),
        "",
        f"![CPU per part and late share]({robot}/splits/splits.png)",
        "",
    ]


def _ms(x: float | None) -> str:
    return "none within the sweep" if x is None else f"{1e3 * x:g} ms"


def _robustness_section(robot: str, r: dict[str, Any]) -> list[str]:
    """Delay margins, measured beside the linear theory, and the step response under a typical impairment."""
    out: list[str] = []
    margins = [(link, r[f"margin_{link}"]) for link in ("angle", "local") if f"margin_{link}" in r]
    if margins:
        out += [
            "### Robustness: delay margins",
            "",
            "Smallest delay on every link of a class at which the arm goes unstable (lockstep, whole control "
            "steps), measured from the growth of an oscillation after a 0.02 rad offset of every joint, beside "
            "the loop linearized at q0 (spectral radius over one decoupler period; docs/theory.md).",
            "",
            "| links | predicted | measured | difference |",
            "| --- | --- | --- | --- |",
        ]
        for link, m in margins:
            diff = (
                "not resolved (one step)"
                if m.get("resolved") is False and m["measured_margin_s"] is not None
                else "-"
                if m["relative_difference"] is None
                else f"{100 * m['relative_difference']:+.1f} %"
            )
            name = "peer angles (decoupler)" if link == "angle" else "own sense and cmd (PD and torque loops)"
            out.append(f"| {name} | {_ms(m['predicted_margin_s'])} | {_ms(m['measured_margin_s'])} | {diff} |")
        out.append("")
        out += [f"![delay margin, {link}]({robot}/delay-margin-{link}/delay_margin.png)" for link, _ in margins]
        out += ["", f"![stability map]({robot}/delay-margin-angle/stability_map.png)", ""]
        a, loc = dict(margins).get("angle"), dict(margins).get("local")
        if a and loc and a["measured_margin_s"] and loc["measured_margin_s"]:
            at_least = "at least " if loc.get("resolved") is False else ""  # the local margin is one step or less
            ratio = a["measured_margin_s"] / loc["measured_margin_s"]
            out += [
                f"The peer links tolerate {at_least}{ratio:.0f} times the "
                "delay of a joint's own loop: the network may sit between the joints' computers, not between "
                "a joint's computer and its own actuator and sensors.",
                "",
            ]
    cases = [
        (k, label)
        for k, label in (("step_impaired", "held decoupler"), ("step_impaired_soh", "second-order hold"))
        if k in r
    ]
    if cases:
        out += [
            f"Step response with `--impair {TYPICAL_IMPAIRMENT}` (seed 1), RMS against eq. 24 along x:",
            "",
            "| decoupler | unimpaired | impaired |",
            "| --- | --- | --- |",
        ]
        clean = {"step_impaired": r.get("step"), "step_impaired_soh": r.get("step_soh")}
        for key, label in cases:
            base = clean[key]
            out.append(f"| {label} | {'-' if base is None else _step_cell(base)} | {_step_cell(r[key])} |")
        out += ["", f"![step response, impaired]({robot}/step-response-impaired/step_response.png)", ""]
    return out


def _redundancy_section(r: dict[str, Any]) -> list[str]:
    out = [
        "### Redundancy (section 2)",
        "",
        "Posture search along the self-motion, predicted:",
        "",
        "| objective | posture | coupling index | PD-only stiffness error |",
        "| --- | --- | --- | --- |",
        f"| (start) | {np.round(r['posture']['pd-error']['q_before'], 4).tolist()} "
        f"| {r['posture']['pd-error']['coupling_before']:.3f} "
        f"| {_pct(r['posture']['pd-error']['pd_error_before'])} |",
    ]
    for obj, c in r["posture"].items():
        out.append(
            f"| {obj} | {np.round(c['q_after'], 4).tolist()} | {c['coupling_after']:.3f} "
            f"| {_pct(c['pd_error_after'])} |"
        )
    out += [
        "",
        "Measured with static-stiffness, the error without the decoupler for each choice:",
        "",
        "| choice | with decoupler vs K_x | without, vs K_x | without, vs its PD-only prediction |",
        "| --- | --- | --- | --- |",
    ]
    for key, label in (
        ("static", "start posture, extra coordinate held (augmented J)"),
        ("static_optimized", "posture found by the pd-error search (augmented J)"),
        ("static_nullspace", "start posture, self-motion held in the nullspace"),
    ):
        if key in r:
            st = r[key]
            out.append(
                f"| {label} | {_pct(st['with_decoupler']['error_vs_desired'])} "
                f"| {_pct(st['without_decoupler']['error_vs_desired'])} | {_pct(_pd_only(st))} |"
            )
    out.append("")
    return out
