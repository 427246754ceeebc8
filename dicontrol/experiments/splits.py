"""`dic experiment splits`: where each joint's loop runs, the agent's process or its drive, side by side.

For ``--pd-loop agent`` and ``drive`` on one arm: the static stiffness (error against K_x, lockstep),
the step response against eq. 24 (RMS over its window, lockstep; with the held decoupler, and with
second-order peer extrapolation), the delay margins of the peer
links and of the local links (theory beside the in-process measurement), and in real time, at rest
for ``realtime_s`` wall seconds: the late share of command periods, simulated time against wall
time, and the CPU each part used per simulated second (from /proc). docs/theory.md says why the
splits differ.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import MAX_DELAY_S, REALTIME_S
from dicontrol.config.system_config import PD_LOOPS, SystemConfig
from dicontrol.experiments.delay_margin import RUN_S as MARGIN_RUN_S
from dicontrol.experiments.delay_margin import run_delay_margin
from dicontrol.experiments.harness import launched, progress
from dicontrol.experiments.result import ExperimentResult
from dicontrol.experiments.static_stiffness import PROBE_MAGNITUDES, run_static_stiffness
from dicontrol.experiments.step_response import WINDOW_S as STEP_WINDOW_S
from dicontrol.experiments.step_response import run_step_response
from dicontrol.launch.process_memory import cpu_s


def realtime_cost(cfg: SystemConfig, out_dir: Path, seconds: float = REALTIME_S) -> dict[str, Any]:
    """The arm in real time at rest for ``seconds``: late share, simulated over wall time, CPU per part.

    CPU is counted from the first plant state on, between two samples of every part's /proc times,
    and divided by the simulated time the plant advanced meanwhile [ms of CPU per simulated s].
    """
    cfg = replace(cfg, mode="realtime")
    with launched(cfg, out_dir, f"splits on {cfg.robot}, --pd-loop {cfg.pd_loop}, real time") as h:
        assert h.system is not None
        procs = h.system.procs
        k0 = h.run.wait_pair(0)[0].k
        t0, cpu0 = time.monotonic(), {name: cpu_s(p.pid) for name, p in procs.items()}
        time.sleep(seconds)
        h.run.check()
        k1 = h.run.wait_pair(0)[0].k
        t1, cpu1 = time.monotonic(), {name: cpu_s(p.pid) for name, p in procs.items()}
    sim_s = (k1 - k0) * cfg.dt
    if sim_s <= 0:
        raise DicError(f"the plant did not advance in {seconds:g} s of real time")
    cpu: dict[str, float | None] = {}
    for name in procs:
        a, b = cpu0[name], cpu1[name]
        cpu[name] = None if a is None or b is None else 1e3 * (b - a) / sim_s
    agents = [v for name, v in cpu.items() if name.startswith("agent") and v is not None]
    plant = h.plant_stats  # None if the plant did not answer at the end: its figures are then None
    return {
        "late_share": None if plant is None else plant.late_share,
        "late_commands": None if plant is None else list(plant.late_commands),
        "command_periods": None if plant is None else list(plant.command_periods),
        "sim_over_wall": sim_s / (t1 - t0),
        "plant_ticks_missed": None if plant is None or plant.loop is None else plant.loop.deadline_misses,
        "cpu_ms_per_sim_s": cpu,
        "cpu_ms_per_sim_s_total": sum(v for v in cpu.values() if v is not None),
        "cpu_ms_per_sim_s_agent_mean": sum(agents) / len(agents) if agents else None,
    }


def run_splits(
    cfg: SystemConfig, out_dir: Path, realtime_s: float = REALTIME_S, max_delay_s: float = MAX_DELAY_S
) -> ExperimentResult:
    """Every measurement above for both splits of ``cfg``'s arm; write results.json, splits.md, splits.png.
    A comparison: it judges nothing (passed), its summary is the table."""
    rows = {}
    for split in PD_LOOPS:
        rows[split] = split_lockstep(cfg, out_dir, split, max_delay_s)
        rows[split]["realtime"] = realtime_cost(
            replace(cfg, pd_loop=split, mode="lockstep"), out_dir / split / "realtime", realtime_s
        )
    result = write_splits(cfg, out_dir, rows)
    return ExperimentResult("splits", result, True, (table(result),))


def split_lockstep(
    cfg: SystemConfig,
    out_dir: Path,
    split: str,
    max_delay_s: float = MAX_DELAY_S,
    magnitudes: tuple[float, ...] = PROBE_MAGNITUDES,
    window_s: float = STEP_WINDOW_S,
    run_s: float = MARGIN_RUN_S,
) -> dict[str, Any]:
    """The lockstep measurements of one split (stiffness, step responses, delay margins), in ``out_dir/split``;
    ``magnitudes``, ``window_s`` [s] and ``run_s`` [s] are the static probes, the steps' window and the
    simulated time per delay of the margins' bisection (each experiment's own default unless given)."""
    one = replace(cfg, pd_loop=split, mode="lockstep")
    sub = out_dir / split
    progress(f"splits on {cfg.robot}: --pd-loop {split}")
    static = run_static_stiffness(one, sub / "static-stiffness", modes=(True,), magnitudes=magnitudes)
    step = run_step_response(one, sub / "step-response", window_s=window_s)
    second = run_step_response(replace(one, peer_hold="second"), sub / "step-response-second-order", window_s=window_s)
    margins = {
        link: run_delay_margin(
            one, sub / f"delay-margin-{link}", link, max_delay_s=max_delay_s, map_rates_hz=(100.0,), run_s=run_s
        )
        for link in ("angle", "local")
    }
    return split_row(static, step, second, margins)


def split_row(
    static: Mapping[str, Any], step: Mapping[str, Any], second: Mapping[str, Any], margins: Mapping[str, Any]
) -> dict[str, Any]:
    """One split's lockstep row from its experiments' results: the static stiffness (with the decoupler), the
    step responses with the zero-order and second-order holds, and the delay margins by link ("angle", "local")."""
    return {
        "static_error_vs_desired": static["with_decoupler"]["error_vs_desired"],
        "step_rms_relative": step["rms_error_relative"][step["axis"]]
        if "axis" in step
        else next(iter(step["rms_error_relative"].values())),
        "step_passed": step["passed"],
        "step_second_order_rms_relative": second["rms_error_relative"][second["axis"]],
        "step_second_order_passed": second["passed"],
        "delay_margin": {
            link: {
                "predicted_s": m["predicted_margin_s"],
                "measured_s": m["measured_margin_s"],
                "relative_difference": m["relative_difference"],
            }
            for link, m in margins.items()
        },
    }


def write_splits(cfg: SystemConfig, out_dir: Path, rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """results.json, splits.md and splits.png of both splits' rows (each with its ``realtime`` cost)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    result: dict[str, Any] = {"robot": cfg.robot, "splits": {split: rows[split] for split in PD_LOOPS}}
    (out_dir / "results.json").write_text(json.dumps(result, indent=2, default=str))
    (out_dir / "splits.md").write_text(table(result) + "\n")
    plot_splits(result, out_dir / "splits.png")
    return result


def _ms(x: float | None) -> str:
    return "none in the sweep" if x is None else f"{x * 1e3:.0f} ms"


def table(result: dict[str, Any]) -> str:
    """The comparison as a Markdown table: one row per measurement, one column per split."""
    sp = result["splits"]
    cols = [s for s in PD_LOOPS if s in sp]
    rows = [
        ("static stiffness, error against K_x", lambda r: f"{100 * r['static_error_vs_desired']:.2f} %"),
        ("step response, RMS against eq. 24, held decoupler", lambda r: f"{100 * r['step_rms_relative']:.2f} %"),
        (
            "step response, RMS against eq. 24, second-order peer extrapolation",
            lambda r: (
                "-"
                if "step_second_order_rms_relative" not in r
                else f"{100 * r['step_second_order_rms_relative']:.2f} %"
            ),
        ),
        (
            "peer links' delay margin, predicted / measured",
            lambda r: (
                f"{_ms(r['delay_margin']['angle']['predicted_s'])} / {_ms(r['delay_margin']['angle']['measured_s'])}"
            ),
        ),
        (
            "own loop's links' delay margin, predicted / measured",
            lambda r: (
                f"{_ms(r['delay_margin']['local']['predicted_s'])} / {_ms(r['delay_margin']['local']['measured_s'])}"
            ),
        ),
        ("real time: late command periods", lambda r: f"{100 * (r['realtime']['late_share'] or 0):.3f} %"),
        ("real time: simulated / wall time", lambda r: f"{r['realtime']['sim_over_wall']:.3f}"),
        (
            "real time: CPU per simulated second, all parts",
            lambda r: f"{r['realtime']['cpu_ms_per_sim_s_total']:.0f} ms",
        ),
        (
            "real time: CPU per simulated second, plant / one agent (mean)",
            lambda r: (
                f"{r['realtime']['cpu_ms_per_sim_s']['plant']:.0f} / "
                f"{r['realtime']['cpu_ms_per_sim_s_agent_mean']:.0f} ms"
            ),
        ),
    ]
    head = f"| {result['robot']} | " + " | ".join(f"`--pd-loop {c}`" for c in cols) + " |"
    lines = [head, "|" + " --- |" * (len(cols) + 1)]
    lines += [f"| {name} | " + " | ".join(fmt(sp[c]) for c in cols) + " |" for name, fmt in rows]
    return "\n".join(lines)


def plot_splits(result: dict[str, Any], path: Path) -> None:
    """CPU per simulated second of each part, per split (real time), beside the late share."""
    import numpy as np

    from dicontrol.experiments.figures import _pyplot, _save

    plt = _pyplot()
    sp = result["splits"]
    cols = [s for s in PD_LOOPS if s in sp]
    parts = sorted(
        {p for c in cols for p in sp[c]["realtime"]["cpu_ms_per_sim_s"]},
        key=lambda p: (not p.startswith("plant"), not p.startswith("agent"), p),
    )
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(11, 4.2), gridspec_kw={"width_ratios": [3, 1]})
    x = np.arange(len(parts))
    w = 0.8 / len(cols)
    for i, c in enumerate(cols):
        vals = [sp[c]["realtime"]["cpu_ms_per_sim_s"].get(p) or 0.0 for p in parts]
        ax.bar(x + i * w - 0.4 + w / 2, vals, w, label=f"--pd-loop {c}")
    ax.set_xticks(x, parts, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("CPU per simulated second [ms]")
    ax.axhline(1000.0, color="gray", lw=0.8, ls=":")
    ax.legend(fontsize=8)
    ax.grid(True, axis="y", alpha=0.3)
    late = [100 * (sp[c]["realtime"]["late_share"] or 0.0) for c in cols]
    ax2.bar(cols, late, color=["C0", "C1"][: len(cols)])
    ax2.set_ylabel("late command periods [%]")
    ax2.set_yscale("symlog", linthresh=0.01)
    ax2.grid(True, axis="y", alpha=0.3)
    fig.suptitle(f"{result['robot']}: each joint's loop in its agent or in its drive (real time, 2 cores)")
    _save(plt, fig, path)
