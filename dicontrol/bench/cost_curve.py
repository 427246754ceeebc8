"""`dic bench --cost-curve`: how an agent's cost grows with the number of joints, beside the bare floor.

For each N, the synthetic chain of N joints with the drives (``--pd-loop drive``, 1 kHz drives, the agents at
the decoupler rate):

- in real time for ``seconds``: each agent's CPU per decoupler period [ms] (from /proc, over simulated time,
  dicontrol/experiments/splits.realtime_cost) and the late share of the command periods;
- the bare floor of the same message pattern in the same run (dicontrol/bench/peer_floor.py): N processes each
  taking one sensing and N - 1 peers' angles a period and putting a command and an angle, no control law;
- in lockstep, the steps per second over real processes (dicontrol/bench/bench.py).

The model of the cost is a fixed part per period and a part per delivery: ``cpu = a + b * d`` with ``d =
deliveries_per_period(N)``, fitted by least squares on every other N and checked on the N left out of the fit
(``fit_cost``). The same model is fitted to the floor.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from dicontrol.common.errors import DicError
from dicontrol.config.system_config import SystemConfig


def deliveries_per_period(joints: int, pd_loop: str = "drive", decoupler_period_steps: int = 10) -> int:
    """The messages one agent takes a decoupler period on the hot path: its peers' angles (N - 1) and its own
    sensing (once a period with the drives, every control step with the agent split). Gain rows, at the
    schedule rate, are left out.

    Args:
        joints: N, the agents of the arm.
        pd_loop: "drive" or "agent".
        decoupler_period_steps: Control steps per decoupler period (R).
    """
    if joints < 1:
        raise ValueError(f"an arm has at least one joint, not {joints}")
    return joints - 1 + (1 if pd_loop == "drive" else decoupler_period_steps)


@dataclass(frozen=True)
class CostFit:
    """``cpu = fixed_ms + per_delivery_ms * deliveries`` [ms per period], fitted on ``fitted`` and checked on
    ``held_out`` (the numbers of joints), with the largest relative error on the held-out points."""

    fixed_ms: float
    per_delivery_ms: float
    fitted: tuple[int, ...]
    held_out: tuple[int, ...]
    held_out_max_error: float | None

    def predict(self, deliveries: float) -> float:
        """The model's CPU per period [ms] for ``deliveries`` per period."""
        return self.fixed_ms + self.per_delivery_ms * deliveries


def fit_cost(joints: list[int], deliveries: list[float], cpu_ms: list[float]) -> CostFit:
    """Fit ``cpu_ms = a + b * deliveries`` on every other point (by increasing N: the first, the third, ...) and
    check it on the others.

    Args:
        joints: N of each point, shape (P,), P >= 2.
        deliveries: Deliveries per period of each point, shape (P,).
        cpu_ms: The measured CPU per period [ms] of each point, shape (P,).

    Returns the fit; ``held_out_max_error`` is max |predicted - measured| / measured over the points left out
    (None when there are fewer than three points: all are used).
    """
    if not len(joints) == len(deliveries) == len(cpu_ms) or len(joints) < 2:
        raise ValueError("a fit needs at least two points, each with its deliveries and CPU")
    order = np.argsort(joints)
    n, d, c = (np.asarray(v, dtype=float)[order] for v in (joints, deliveries, cpu_ms))
    fit_idx = np.arange(len(n)) if len(n) < 3 else np.arange(0, len(n), 2)
    held = np.setdiff1d(np.arange(len(n)), fit_idx)
    A = np.column_stack([np.ones(len(fit_idx)), d[fit_idx]])
    (a, b), *_ = np.linalg.lstsq(A, c[fit_idx], rcond=None)
    err = None
    if len(held):
        err = float(np.max(np.abs(a + b * d[held] - c[held]) / c[held]))
    return CostFit(float(a), float(b), tuple(int(v) for v in n[fit_idx]), tuple(int(v) for v in n[held]), err)


def run_cost_curve(make_cfg: Any, joints: list[int], seconds: float, lockstep_steps: int, out: Path) -> dict[str, Any]:
    """Measure every N of ``joints`` (see the module's docstring); write cost.json (after every point), cost.md and
    cost.png into ``out``; return the report.

    Args:
        make_cfg: ``robot name -> SystemConfig`` (the command line's flags applied to it; the split is forced to
            the drives).
        joints: The numbers of joints, each a chain (2..28).
        seconds: Real time per point, for the arm and for the floor [s].
        lockstep_steps: Lockstep steps per point over real processes (0: not measured).
        out: The output folder.
    """
    from dicontrol.bench.bench import run_bench
    from dicontrol.bench.peer_floor import run_peer_floor
    from dicontrol.cluster.code_version import commit
    from dicontrol.experiments.splits import realtime_cost

    if not joints or seconds <= 0:
        raise DicError(f"a cost curve needs joints and a positive duration, got {joints} and {seconds:g} s")
    cfgs = {n: replace(make_cfg(f"chain{n}"), pd_loop="drive") for n in joints}  # bad N refused before any run
    out.mkdir(parents=True, exist_ok=True)
    points: list[dict[str, Any]] = []
    report: dict[str, Any] = {"commit": commit(), "seconds": seconds, "lockstep_steps": lockstep_steps}
    t0 = time.monotonic()
    for i, n in enumerate(joints):
        cfg: SystemConfig = cfgs[n]
        left = "" if i == 0 else f", about {(time.monotonic() - t0) / i * (len(joints) - i) / 60:.0f} min left"
        print(f"cost curve: {i + 1}/{len(joints)}: chain{n}{left}", file=sys.stderr, flush=True)
        rt = realtime_cost(replace(cfg, mode="realtime"), out / f"chain{n}", seconds)
        floor = run_peer_floor(n, seconds, cfg.decoupler_rate_hz)
        lock = run_bench(replace(cfg, mode="lockstep"), lockstep_steps) if lockstep_steps else None
        agent_ms = rt["cpu_ms_per_sim_s_agent_mean"]
        points.append(
            {
                "joints": n,
                "deliveries_per_period": deliveries_per_period(n, "drive", cfg.decoupler_period_steps),
                "agent_cpu_ms_per_period": None if agent_ms is None else agent_ms / cfg.decoupler_rate_hz,
                "floor_cpu_ms_per_period": floor["cpu_ms_per_period"],
                "floor_angles_per_period": floor["angles_per_period"],
                "floor_late_periods": floor["late_periods"],
                "late_share": rt["late_share"],
                "sim_over_wall": rt["sim_over_wall"],
                "plant_cpu_ms_per_sim_s": rt["cpu_ms_per_sim_s"].get("plant"),
                "lockstep_steps_per_s": None if lock is None else lock["steps_per_s"],
                "lockstep_safe_stop": None if lock is None else lock.get("safe_stop"),
            }
        )
        report["points"] = points
        (out / "cost.json").write_text(json.dumps(report, indent=2))
    report["fits"] = fits(points)
    (out / "cost.json").write_text(json.dumps(report, indent=2))
    (out / "cost.md").write_text(table(report) + "\n")
    plot_cost(report, out / "cost.png")
    return report


def fits(points: list[dict[str, Any]]) -> dict[str, Any]:
    """The model fitted to the agents' CPU and to the floor's (see ``fit_cost``), as plain data."""
    result: dict[str, Any] = {}
    for name, key in (("agent", "agent_cpu_ms_per_period"), ("floor", "floor_cpu_ms_per_period")):
        usable = [p for p in points if p.get(key) is not None]
        if len(usable) >= 2:
            result[name] = asdict(
                fit_cost(
                    [p["joints"] for p in usable],
                    [p["deliveries_per_period"] for p in usable],
                    [p[key] for p in usable],
                )
            )
    return result


def held_real_time(points: list[dict[str, Any]], bound: float = 1e-3) -> int | None:
    """The largest N whose late share was under ``bound`` (this project's target, 0.1 %), every smaller N measured
    having held too; None if the smallest did not."""
    best = None
    for p in sorted(points, key=lambda p: p["joints"]):
        if p["late_share"] is None or p["late_share"] >= bound:
            break
        best = p["joints"]
    return best


def table(report: dict[str, Any]) -> str:
    """The points as a Markdown table, and the fits below it."""
    lines = [
        "| N | deliveries / period | agent CPU / period [ms] | floor CPU / period [ms] | agent / floor | "
        "late share (real time) | lockstep steps/s |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for p in report["points"]:
        agent, floor = p["agent_cpu_ms_per_period"], p["floor_cpu_ms_per_period"]
        ratio = "–" if agent is None or not floor else f"{agent / floor:.2f}"
        late = "–" if p["late_share"] is None else f"{100 * p['late_share']:.3f} %"
        lock = "–" if p["lockstep_steps_per_s"] is None else f"{p['lockstep_steps_per_s']:,.0f}"
        if p.get("lockstep_safe_stop"):
            lock += " (SAFE STOP)"
        lines.append(
            f"| {p['joints']} | {p['deliveries_per_period']} | {'–' if agent is None else f'{agent:.3f}'} | "
            f"{floor:.3f} | {ratio} | {late} | {lock} |"
        )
    lines.append("")
    for name, f in (report.get("fits") or {}).items():
        err = "not checked" if f["held_out_max_error"] is None else f"{100 * f['held_out_max_error']:.1f} %"
        lines.append(
            f"- {name}: {f['fixed_ms']:.3f} ms + {1e3 * f['per_delivery_ms']:.1f} µs per delivery, fitted on N = "
            f"{', '.join(map(str, f['fitted']))}; on N = {', '.join(map(str, f['held_out'])) or '–'} left out, at "
            f"most {err} off"
        )
    held = held_real_time(report["points"])
    lines.append(
        f"- real time held (under 0.1 % late) up to N = {held}" if held else "- real time held at no N measured"
    )
    return "\n".join(lines)


def plot_cost(report: dict[str, Any], path: Path) -> None:
    """The agents' and the floor's CPU per period against N with their fits, and the late share against N."""
    from dicontrol.experiments.figures import _pyplot, _save

    plt = _pyplot()
    pts = report["points"]
    n = np.array([p["joints"] for p in pts])
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for key, name, style in (("agent_cpu_ms_per_period", "agent", "o-"), ("floor_cpu_ms_per_period", "floor", "s-")):
        ys = [p[key] for p in pts]
        ok = [i for i, y in enumerate(ys) if y is not None]
        ax1.plot(n[ok], [ys[i] for i in ok], style, label=f"{name}, measured")
        f = (report.get("fits") or {}).get(name)
        if f:
            d = np.array([p["deliveries_per_period"] for p in pts])
            ax1.plot(n, f["fixed_ms"] + f["per_delivery_ms"] * d, "--", color="grey")
    ax1.set_xlabel("joints N")
    ax1.set_ylabel("CPU per agent per decoupler period [ms]")
    ax1.legend()
    ax1.set_title("cost per agent (dashed: fixed + per delivery)")
    late = [(p["joints"], 100 * p["late_share"]) for p in pts if p["late_share"] is not None]
    if late:
        ax2.semilogy([x for x, _ in late], [max(y, 1e-3) for _, y in late], "o-")
    ax2.axhline(0.1, color="grey", linestyle=":", label="0.1 % (this project's target)")
    ax2.set_xlabel("joints N")
    ax2.set_ylabel("late command periods [%] (0 drawn at 0.001)")
    ax2.legend()
    ax2.set_title("real time with the drives")
    fig.suptitle(f"dic bench --cost-curve ({report.get('commit') or 'no commit'})")
    _save(plt, fig, path)
