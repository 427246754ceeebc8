"""docs/performance.md's rendered blocks: the two splits side by side from the report, the benchmark sweeps
and the soaks, each from its committed file."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from dicontrol.common.errors import DicError
from dicontrol.pages.formats import load, ms, pct, run_commit


def splits_table(root: Path) -> str:
    """Both splits on each report arm: real time (late share, CPU per part) and lockstep (stiffness, steps,
    delay margins), from the ``splits`` section of docs/report/report.json."""
    report = load(root, "docs/report/report.json")
    arms = [a for a, r in report.items() if "splits" in r]  # in the report's order
    if not arms:
        raise DicError("docs/report/report.json has no splits section: run `dic report --out docs/report`")
    cols = [(a, s) for a in arms for s in ("agent", "drive")]

    def row(label: str, fmt: Callable[[dict[str, Any]], str]) -> str:
        return f"| {label} | " + " | ".join(fmt(report[a]["splits"]["splits"][s]) for a, s in cols) + " |"

    def late(r: dict[str, Any]) -> str:
        rt = r["realtime"]
        late, periods = sum(rt["late_commands"]), sum(rt["command_periods"])
        return f"{pct(rt['late_share'] or 0, 3)} ({late:,} of {periods:,})"

    def margin(link: str) -> Callable[[dict[str, Any]], str]:
        def one(r: dict[str, Any]) -> str:
            m = r["delay_margin"][link]
            return f"{ms(m['measured_s'])} ({ms(m['predicted_s'])}) ms"

        return one

    lines = [
        "| | " + " | ".join(f"{a}: `{s}`" for a, s in cols) + " |",
        "| --- |" + " --- |" * len(cols),
        row("real time: late command periods", late),
        row("real time: simulated over wall time", lambda r: f"{r['realtime']['sim_over_wall']:.3f}"),
        row(
            "real time: CPU per simulated second, all parts",
            lambda r: f"{r['realtime']['cpu_ms_per_sim_s_total']:,.0f} ms",
        ),
        row(
            "real time: CPU per simulated second, the plant / one agent (mean)",
            lambda r: (
                f"{r['realtime']['cpu_ms_per_sim_s']['plant']:,.0f} / "
                f"{r['realtime']['cpu_ms_per_sim_s_agent_mean']:,.0f} ms"
            ),
        ),
        row("static stiffness, error against K_x", lambda r: pct(r["static_error_vs_desired"])),
        row("step response, RMS against eq. 24, held decoupler", lambda r: pct(r["step_rms_relative"])),
        row(
            "step response, RMS against eq. 24, second-order peer extrapolation",
            lambda r: pct(r["step_second_order_rms_relative"]) if "step_second_order_rms_relative" in r else "–",
        ),
        row("delay margin of the peer links, measured (predicted)", margin("angle")),
        row("delay margin of a joint's own links, measured (predicted)", margin("local")),
    ]
    return "\n".join(
        [
            *lines,
            "",
            "*From the splits section of docs/report/report.json (`dic report` on "
            f"{run_commit(root, 'docs/report')}. Late periods, over every joint: with `agent` the control steps "
            "integrated with a held command, with `drive` the decoupler periods whose command came too late; "
            "each arm's figures are in docs/report/ARM/splits/).*",
        ]
    )


def bench_sweep(root: Path, folder: str) -> str:
    """The table of a committed `dic bench --sweep` (``folder``/sweep.json, relative to ``root``), with the
    command that made it and its commit."""
    from dicontrol.bench.sweep import table

    report = load(root, f"{folder}/sweep.json")
    flags = f"--mode {report['mode']}" + (f" --pd-loop {report['pd_loop']}" if report.get("pd_loop") else "")
    on = f"on {report['commit']}" if report.get("commit") else "its file records no commit"
    return "\n".join(
        [
            table(report),
            "",
            f"*`dic bench --sweep {flags} --repeats {report['repeats']} --steps {report['steps']}` "
            f"({folder}/sweep.json, {on}; medians, min..max, of alternating runs).*",
        ]
    )


def soak_table(root: Path) -> str:
    """Every committed soak (docs/soak/*.json): the arm, how it ran, and whether it held."""
    files = sorted((root / "docs" / "soak").glob("*.json"))
    if not files:
        raise DicError("docs/soak/ holds no soak result: run `dic soak --out DIR` and commit DIR/soak.json")
    lines = [
        "| file | arm | split | minutes | passed | late command periods | safe stop | memory flat | commit |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for path in files:
        r = load(root, str(path.relative_to(root)))
        stop = r.get("safe_stop")
        where = (
            "none"
            if stop is None
            else f"at step {stop['step']:,}, joint {stop['joint']} at {abs(stop['velocity_rad_s']):.2f} rad/s"
        )
        flat = next(ok for name, ok in r["checks"].items() if "memory flat" in name)
        lines.append(
            f"| {path.name} | {r['robot']} | {r.get('pd_loop', '–')} | {r['minutes']:g} | "
            f"{'yes' if r['passed'] else 'no'} | "
            f"{'–' if r['late_fraction'] is None else pct(r['late_fraction'], 2)} | {where} | "
            f"{'yes' if flat else 'no'} | {r.get('commit') or '–'} |"
        )
    return "\n".join(
        [
            *lines,
            "",
            "*`dic soak --robot R --minutes M [--pd-loop P]` in real time, its soak.json committed as docs/soak/FILE "
            "(–: the file is older than the soak's record of it).*",
        ]
    )


def soak_memory(root: Path, rel: str) -> str:
    """One committed soak's memory, part by part (``rel``: its soak.json relative to ``root``): the first and
    last samples, the rise over the second half and the Theil–Sen slope the flatness check carries over the
    run."""
    r = load(root, rel)
    lines = ["| part | first | last | second half: rise | slope |", "| --- | --- | --- | --- | --- |"]

    def mb(x: float, signed: bool = False) -> str:
        return "0" if round(x, 2) == 0 else (f"{x:+.2f} MB" if signed else f"{x:.1f} MB")

    for part, g in r["memory"].items():
        slope = "0" if round(g["slope_mb_per_min"], 3) == 0 else f"{g['slope_mb_per_min']:+.3f} MB/min"
        lines.append(
            f"| {part} | {mb(g['first_mb'])} | {mb(g['last_mb'])} | {mb(g['second_half_rise_mb'], True)} | {slope} |"
        )
    refused = sum(n for counts in r["rejected"].values() for n in counts.values())
    on = f"on {r['commit']}" if r.get("commit") else "its file records no commit"
    return "\n".join(
        [
            *lines,
            "",
            f"*{rel} ({r['robot']}, {r.get('pd_loop', 'split not recorded')}, {r['minutes']:g} min in "
            f"{r['mode']}, {on}): {r['steps']:,} steps, {refused:,} messages refused.*",
        ]
    )


def suite_time(root: Path) -> str:
    """README.md: the quick start's two commands in a fresh clone (docs/suite/fresh-clone.json, written by
    `python -m dicontrol.bench.fresh_clone`): how long the suite took, what it counted, on which commit."""
    r = load(root, "docs/suite/fresh-clone.json")
    counts = ", ".join(f"{n} {word}" for word, n in r["counts"].items()) or "no summary"
    minutes, seconds = divmod(round(r["tests_s"]), 60)
    verdict = "both passed" if r["setup_exit"] == 0 and r["tests_exit"] == 0 else "NOT both passed"
    return (
        f"*In a fresh clone of {r['commit']} on {r['cores']} cores: `./setup.sh` (install and demo) took "
        f"{round(r['setup_s'] / 60, 1):g} min, the suite {minutes} min {seconds} s ({counts}); {verdict} "
        "(docs/suite/fresh-clone.json, `python -m dicontrol.bench.fresh_clone`).*"
    )


def cost_curve(root: Path, folder: str) -> str:
    """The table and fits of a committed `dic bench --cost-curve` (``folder``/cost.json, relative to ``root``),
    its figure, and the command that made it with its commit."""
    from dicontrol.bench.cost_curve import table

    report = load(root, f"{folder}/cost.json")
    if not report.get("points"):
        raise DicError(f"{folder}/cost.json holds no point")
    joints = ",".join(str(p["joints"]) for p in report["points"])
    on = f"on {report['commit']}" if report.get("commit") else "its file records no commit"
    return "\n".join(
        [
            table(report),
            "",
            f"![CPU per agent per period and late share against N]({folder.removeprefix('docs/')}/cost.png)",
            "",
            f"*`dic bench --cost-curve --joints {joints} --seconds {report['seconds']:g} --steps "
            f"{report['lockstep_steps']}` ({folder}/cost.json, {on}; one run per point).*",
        ]
    )


BLOCKS: dict[str, Callable[[Path], str]] = {
    "splits-table": splits_table,
    "soak-table": soak_table,
    "suite-time": suite_time,
}
BLOCKS_WITH_ARGUMENT: dict[str, Callable[[Path, str], str]] = {
    "bench-sweep": bench_sweep,
    "soak-memory": soak_memory,
    "cost-curve": cost_curve,
}
