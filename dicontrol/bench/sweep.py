"""`dic bench --sweep`: the loop's rate against the number of joints, each beside the in-process loop.

Every system of the sweep (the named arms and synthetic chains of N joints) is
run ``repeats`` times; the runs alternate (all systems once, then all again),
so that a slow spell of this shared machine spreads over every system instead
of landing on one. Each run is a fresh launch of the real processes
(dicontrol/bench/bench.py); the table gives medians and the spread (min..max).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import SWEEP_CHAIN_SIZES
from dicontrol.config.system_config import SystemConfig
from dicontrol.model.robots import ROBOTS, get_robot

METRICS = ("steps_per_s", "step_p50_us", "step_p99_us", "local_steps_per_s", "late_fraction", "deadline_share")


def sweep_systems(named: tuple[str, ...] | None = None, chains: tuple[int, ...] = SWEEP_CHAIN_SIZES) -> list[str]:
    """The systems of a sweep: ``named`` arms (default: every arm of the catalogue), then a chain of each size."""
    return [*(ROBOTS if named is None else named), *(f"chain{n}" for n in chains)]


def summarize(runs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per system: joints, number of runs, and per metric the median, min and max over its runs."""
    out = []
    for robot in dict.fromkeys(r["robot"] for r in runs):
        mine = [r for r in runs if r["robot"] == robot]
        row: dict[str, Any] = {"robot": robot, "joints": mine[0]["joints"], "runs": len(mine)}
        stops = [r["safe_stop"]["step"] for r in mine if r.get("safe_stop")]
        if stops:  # the arm went unstable in these runs: braked from that step on
            row["safe_stops"] = {"runs": len(stops), "first_step": min(stops)}
        for m in METRICS:
            vals = [r[m] for r in mine if r.get(m) is not None]
            if vals:
                row[m] = {"median": float(np.median(vals)), "min": float(min(vals)), "max": float(max(vals))}
        out.append(row)
    return out


def run_sweep(
    make_cfg: Any, systems: list[str], steps: int, repeats: int, out: Path, mode: str = "lockstep"
) -> dict[str, Any]:
    """Run every system ``repeats`` times, alternating; write ``sweep.json``, ``sweep.md`` (the table) and
    ``sweep.png`` into ``out``.

    Args:
        make_cfg: ``robot name -> SystemConfig`` (the command line's flags applied to that robot).
        systems: Robot names, e.g. from sweep_systems().
        steps: Control steps per run.
        repeats: Runs per system.
        out: Output folder (created).
        mode: "lockstep" or "realtime".
    """
    from dicontrol.bench.bench import run_bench
    from dicontrol.cluster.code_version import commit

    code_commit = commit()

    if not systems or repeats < 1:
        raise DicError(f"a sweep needs at least one system and one repeat, got {systems} and {repeats}")
    for name in systems:
        get_robot(name)  # a bad name fails before the first launch, not after an hour
    out.mkdir(parents=True, exist_ok=True)
    runs: list[dict[str, Any]] = []
    total, t0 = len(systems) * repeats, time.monotonic()
    for rep in range(repeats):
        for name in systems:
            cfg: SystemConfig = make_cfg(name)
            done = len(runs)
            left = 0.0 if done == 0 else (time.monotonic() - t0) / done * (total - done)
            eta = "" if done == 0 else f", about {left / 60:.0f} min left" if left > 120 else f", {left:.0f} s left"
            print(f"sweep: run {done + 1}/{total}: {name} ({mode}, repeat {rep + 1}){eta}", file=sys.stderr, flush=True)
            result = run_bench(cfg, steps)
            result["repeat"] = rep
            runs.append(result)
            report = {
                "commit": code_commit,
                "mode": mode,
                "pd_loop": cfg.pd_loop,
                "steps": steps,
                "repeats": repeats,
                "runs": runs,
                "summary": summarize(runs),
            }
            (out / "sweep.json").write_text(json.dumps(report, indent=2))  # after every run: nothing lost
    (out / "sweep.md").write_text(table(report) + "\n")
    plot_sweep(report, out / "sweep.png")
    return report


def table(report: dict[str, Any]) -> str:
    """The summary as a Markdown table (medians, spread in brackets)."""
    rt = report["mode"] == "realtime"
    head = "| system | joints | steps/s | step p50 [µs] | step p99 [µs] | in-process steps/s |"
    head += " late commands | plant ticks missed |" if rt else ""
    lines = [head, "|" + " --- |" * (head.count("|") - 1)]

    def cell(row: dict[str, Any], m: str, fmt: str = "{:.0f}", scale: float = 1.0) -> str:
        v = row.get(m)
        if v is None:
            return "–"
        return f"{fmt.format(v['median'] * scale)} ({fmt.format(v['min'] * scale)}..{fmt.format(v['max'] * scale)})"

    for row in report["summary"]:
        stop = row.get("safe_stops")
        name = row["robot"] + (
            f" (SAFE STOP in {stop['runs']} of {row['runs']} runs, from step {stop['first_step']:,}: a braked arm)"
            if stop
            else ""
        )
        line = (
            f"| {name} | {row['joints']} | {cell(row, 'steps_per_s')} | {cell(row, 'step_p50_us')} | "
            f"{cell(row, 'step_p99_us')} | {cell(row, 'local_steps_per_s')} |"
        )
        if rt:
            line += (
                f" {cell(row, 'late_fraction', '{:.3f}', 100.0)} % | {cell(row, 'deadline_share', '{:.1f}', 100.0)} % |"
            )
        lines.append(line)
    return "\n".join(lines)


def plot_sweep(report: dict[str, Any], path: Path) -> None:
    """Steps/s and step p99 against the number of joints: chains as lines, named arms as labelled points."""
    from dicontrol.experiments.figures import _pyplot, _save

    plt = _pyplot()
    rows = report["summary"]
    chains = sorted((r for r in rows if r["robot"].startswith("chain")), key=lambda r: r["joints"])
    named = [r for r in rows if not r["robot"].startswith("chain")]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, metric, label in ((ax1, "steps_per_s", "steps/s"), (ax2, "step_p99_us", "step p99 [µs]")):
        for series, style, name in ((chains, "o-", "chain of N joints"), (named, "s", None)):
            pts = [(r["joints"], r[metric]) for r in series if metric in r]
            if not pts:
                continue
            n = np.array([p[0] for p in pts])
            med = np.array([p[1]["median"] for p in pts])
            err = np.array([[p[1]["median"] - p[1]["min"] for p in pts], [p[1]["max"] - p[1]["median"] for p in pts]])
            ax.errorbar(n, med, yerr=err, fmt=style, capsize=3, label=name or "named arms")
            if name is None:
                for r, x, y in zip(series, n, med, strict=True):
                    ax.annotate(r["robot"], (x, y), textcoords="offset points", xytext=(5, 5), fontsize=8)
        if metric == "steps_per_s":
            local = [(r["joints"], r["local_steps_per_s"]["median"]) for r in chains if "local_steps_per_s" in r]
            if local:
                ax.plot(*zip(*local, strict=True), "k--", lw=1, label="in-process, same system")
            ax.axhline(1000.0, color="gray", lw=0.8, ls=":", label="real time at 1 kHz")
            ax.set_yscale("log")
        ax.set_xlabel("joints (agent processes)")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(
        f"dic bench --sweep ({report['mode']}, --pd-loop {report.get('pd_loop', 'agent')}, "
        f"{report['steps']} steps, {report['repeats']} runs each, "
        "medians and min..max)"
    )
    _save(plt, fig, path)
