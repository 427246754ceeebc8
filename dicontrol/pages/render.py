"""The measured numbers of the project's pages, rendered from the committed result files.

A page marks a rendered block with two HTML comments (invisible in the rendered Markdown)::

    <!-- dic:render report-summary -->
    ...what the renderer wrote: a table, and the files and commit it comes from...
    <!-- /dic:render -->

``python -m dicontrol.pages.render`` rewrites every block of README.md and docs/*.md from the files;
``--check`` says which blocks differ and changes nothing (tests/test_pages.py runs it). A block names its
sources and the commit they ran on, so a reader can tell where a number comes from and when.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from dicontrol.common.errors import DicError
from dicontrol.pages import arm_blocks, performance_blocks, security_blocks, theory_blocks
from dicontrol.pages.formats import large as _large
from dicontrol.pages.formats import load as _load
from dicontrol.pages.formats import pct as _pct
from dicontrol.pages.formats import rms as _rms
from dicontrol.pages.formats import run_commit as _run_commit
from dicontrol.pages.formats import step as _step

BLOCK = re.compile(
    r"(<!-- dic:render (?P<name>[a-z0-9-]+)(?: (?P<arg>[A-Za-z0-9_./-]+))? -->\n)(?P<body>.*?)(<!-- /dic:render -->)",
    re.S,
)
ARMS = ("planar3r", "grla", "panda")


def report_summary(root: Path) -> str:
    """README's results table: every report arm's stiffness, step response and large displacement."""
    report = _load(root, "docs/report/report.json")
    rows = [
        "| robot | static, with decoupler | without | step, held decoupler (paper) / second-order peer "
        "extrapolation | K_eff at the largest load, uncorrected / eq. 41 |",
        "| --- | --- | --- | --- | --- |",
    ]
    for arm, r in report.items():
        rows.append(
            f"| {arm} | {_pct(r['static']['with_decoupler']['error_vs_desired'])} "
            f"| {_pct(r['static']['without_decoupler']['error_vs_desired'], 0)} "
            f"| {_step(r['step'])} / {_step(r['step_soh'])} | {_large(r['large'])} |"
        )
    ur5 = root / "docs/report-ur5/report.json"
    if ur5.is_file():
        r = json.loads(ur5.read_text())["ur5"]
        on = _run_commit(root, "docs/report-ur5")
        rows.append(
            f"| ur5, imported from its URDF ([its report](docs/report-ur5/report.md), on {on}) "
            f"| {_pct(r['static']['with_decoupler']['error_vs_desired'])} "
            f"| {_pct(r['static']['without_decoupler']['error_vs_desired'], 0)} "
            f"| {_step(r['step'])} / {_step(r['step_soh'])} | {_large(r['large'])} |"
        )
    return "\n".join(
        [
            *rows,
            "",
            f"*From docs/report/report.json (`dic report` on {_run_commit(root, 'docs/report')}"
            "; the whole report, with every figure: "
            "[docs/report/report.md](docs/report/report.md)).*",
        ]
    )


def splits_summary(root: Path) -> str:
    """README's splits table: where each joint's loop runs, for planar3r and panda, from the report's splits."""
    report = _load(root, "docs/report/report.json")
    arms = [a for a in ("planar3r", "panda") if a in report]
    sp = {a: report[a]["splits"]["splits"] for a in arms}

    def both(fmt: Callable[[dict[str, Any]], str]) -> str:
        return " | ".join(f"{fmt(sp[a]['agent'])} / {fmt(sp[a]['drive'])}" for a in arms)

    def ms(x: float | None) -> str:
        return "none" if x is None else f"{1e3 * x:.0f}"

    def margin(link: str) -> Callable[[dict[str, Any]], str]:
        return lambda r: (
            f"{ms(r['delay_margin'][link]['measured_s'])} ({ms(r['delay_margin'][link]['predicted_s'])}) ms"
        )

    rows = [
        "| | " + " | ".join(f"{a}: `agent` / `drive`" for a in arms) + " |",
        "| --- |" + " --- |" * len(arms),
        "| real time, late command periods | " + both(lambda r: _pct(r["realtime"]["late_share"] or 0, 3)) + " |",
        "| step, held decoupler / second-order peers | "
        + both(lambda r: f"{_pct(r['step_rms_relative'])}, {_pct(r['step_second_order_rms_relative'])}")
        + " |",
        "| delay margin of the peer links, measured (predicted) | " + both(margin("angle")) + " |",
        "| delay margin of a joint's own links, measured (predicted) | " + both(margin("local")) + " |",
    ]
    return "\n".join(
        [
            *rows,
            "",
            "*From the splits section of docs/report/report.json (`dic report` on "
            f"{_run_commit(root, 'docs/report')}; each split's real-time run lasts 20 s).*",
        ]
    )


def study_summary(root: Path) -> str:
    """docs/studies.md: the committed delay grid's size, wall time and the model's agreement."""
    import csv

    folder = root / "docs/studies/delay-grid"
    with open(folder / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    run = json.loads((folder / "run.json").read_text()) if (folder / "run.json").is_file() else {}
    nominal = [
        r for r in rows if r["nominal_prediction"] == "true" and r["stable"] == "true" and r["rms_error_predicted"]
    ]
    rel = sorted(abs(float(r["rms_error_predicted"]) - float(r["rms_error"])) / float(r["rms_error"]) for r in nominal)
    commits = sorted({r["commit"] for r in rows})
    wall = (
        ""
        if not run
        else f" in {run['wall_s'] / 60:.1f} min of wall time"
        + (f" with {run['workers']} worker processes" if run.get("workers") else "")
    )
    within = sum(x <= 0.10 for x in rel)
    return (
        f"{len(rows)} points{wall} (docs/studies/delay-grid/results.csv, on {', '.join(commits)}). On the "
        f"{len(nominal)} points with fixed delays only that stayed bounded, the linear model's RMS is within "
        f"10 % of the measured one on {within}, and at most {_pct(rel[-1], 1)} off "
        f"(median {_pct(rel[len(rel) // 2], 1)})."
    )


def report_run(root: Path) -> str:
    """docs/performance.md: how long the committed report took, on which commit, with how many workers."""
    if not (root / "docs/report/run.json").is_file():
        return "The committed report has no record of its run (docs/report/run.json): its time is not known."
    run = _load(root, "docs/report/run.json")
    workers = f"{run['jobs']} worker processes" if run.get("jobs") else "one worker process per core"
    return (
        f"The committed report (docs/report/, arms {', '.join(run['robots'])}) took "
        f"{run['wall_s'] / 60:.1f} min of wall time on commit {run['commit']}, its lockstep experiments on a "
        f"local Dask cluster ({workers}), its real-time ones alone afterwards (docs/report/run.json)."
    )


def _from_report(root: Path) -> str:
    return f"*From docs/report/report.json (`dic report` on {_run_commit(root, 'docs/report')}).*"


def margins_table(root: Path) -> str:
    """docs/robustness.md, docs/theory.md: each report arm's delay margins, predicted and measured."""
    report = _load(root, "docs/report/report.json")
    rows = ["| robot | links | predicted | measured | difference |", "| --- | --- | --- | --- | --- |"]
    what = {"angle": "angle (every peer link)", "local": "local (each joint's own sense and cmd)"}

    def ms(x: float) -> str:
        return "below 1 ms" if x <= 0.001 else f"{1e3 * x:.0f} ms"

    for arm, r in report.items():
        for link in ("angle", "local"):
            m = r.get(f"margin_{link}")
            if m is None:
                continue
            diff = (
                f"{100 * m['relative_difference']:+.1f} %".replace("-", "−")
                if m["resolved"] and m["relative_difference"] is not None
                else "not resolved (one step)"
            )
            rows.append(
                f"| {arm} | {what[link]} | {ms(m['predicted_margin_s'])} | {ms(m['measured_margin_s'])} | {diff} |"
            )
    return "\n".join([*rows, "", _from_report(root)])


def impaired_step_table(root: Path) -> str:
    """docs/robustness.md: the step response of each report arm unimpaired and under the typical impairment."""
    report = _load(root, "docs/report/report.json")
    rows = ["| robot | held decoupler (the paper) | `--peer-hold second` |", "| --- | --- | --- |"]
    for arm, r in report.items():
        rows.append(
            f"| {arm} | {_step(r['step'])} → {_step(r['step_impaired'])} "
            f"| {_step(r['step_soh'])} → {_step(r['step_impaired_soh'])} |"
        )
    return "\n".join([*rows, "", _from_report(root)])


def _signed_pct(x: float, digits: int = 2) -> str:
    """A relative error with its sign ("+0.03 %", "−0.4 %"), and none when it rounds to zero."""
    return _pct(0.0, digits) if round(100 * x, digits) == 0 else f"{100 * x:+.{digits}f} %".replace("-", "−")


def _tuple(q: list[float], fmt: str = "g") -> str:
    return "(" + ", ".join(format(x, fmt) for x in q).replace("-", "−") + ")"


def _length(metres: float) -> str:
    return f"{1e3 * metres:g} mm" if metres < 0.01 else f"{1e2 * metres:g} cm"


def static_stiffness_table(root: Path) -> str:
    """docs/results.md: each report arm's stiffness with and without the decoupler, and the error of the PD-only
    prediction without it, from the ``static`` experiment of docs/report/report.json."""
    import numpy as np

    report = _load(root, "docs/report/report.json")
    rows = [
        "| robot | ‖K_eff − K_x‖/‖K_x‖ with decoupler | same, without | without, against PD-only prediction "
        "J⁻ᵀ diag(Z_θ) J⁻¹ (stiffness / compliance) |",
        "| --- | --- | --- | --- |",
    ]
    conditions = []
    for arm, r in report.items():
        st = r["static"]
        wo = st["without_decoupler"]
        loads = sum(1 for s in st["samples"] if s["decoupler"])
        rows.append(
            f"| {arm} ({', '.join(st['task'])}; q0 = {_tuple(st['q0'])}; {loads} loads per setting) "
            f"| {_pct(st['with_decoupler']['error_vs_desired'])} | {_pct(wo['error_vs_desired'], 0)} "
            f"| {_pct(wo['error_vs_pd_only_prediction'])} / "
            f"{_pct(wo['compliance_error_vs_pd_only_prediction'])} |"
        )
        conditions.append(f"{arm} {np.linalg.cond(np.array(st['K_pd_only_prediction'])):.0f}")
    return "\n".join(
        [
            *rows,
            "",
            f"Condition number of the PD-only stiffness, cond(K_pd): {', '.join(conditions)}.",
            "",
            "*From the static-stiffness experiment of docs/report/report.json (`dic report` on "
            f"{_run_commit(root, 'docs/report')}).*",
        ]
    )


def step_holds_table(root: Path) -> str:
    """docs/results.md: each report arm's step response against eq. 24 with each peer hold (``step``,
    ``step_foh``, ``step_soh`` of docs/report/report.json), and whether the report's second run of the held and
    the second-order steps (its splits section, ``--pd-loop agent``) measured the same."""
    report = _load(root, "docs/report/report.json")
    rows = ["| robot | decoupler between its 100 Hz refreshes | x |", "| --- | --- | --- |"]
    for arm, r in report.items():
        if arm == "planar3r":  # the arm the page studies closest: one row per hold, said in full
            rows += [
                f"| {arm} | peer data held (the paper) | {_step(r['step'])} |",
                f"| {arm} | `--peer-hold first`: angles extrapolated with the velocity | {_step(r['step_foh'])} |",
                f"| {arm} | `--peer-hold second`: angles and velocities extrapolated with the acceleration "
                f"| **{_step(r['step_soh'])}** |",
            ]
        else:
            rows.append(
                f"| {arm} | held / first / second | {_step(r['step'])} / {_step(r['step_foh'])} / "
                f"{_step(r['step_soh'])} |"
            )
    split = [(r, r["splits"]["splits"]["agent"]) for r in report.values() if "splits" in r]
    again = [
        *((_rms(r["step"]), s["step_rms_relative"]) for r, s in split),
        *((_rms(r["step_soh"]), s["step_second_order_rms_relative"]) for r, s in split),
    ]
    worst = max((abs(a - b) for a, b in again), default=None)
    rerun = (
        ""
        if worst is None
        else "Run again with the same settings by the report's splits section "
        "(`--pd-loop agent`, what `auto` takes in lockstep), the held and the second-order steps measured "
        + (
            "the same RMS to the last digit on every arm."
            if worst == 0
            else f"an RMS up to {100 * worst:.3f} percentage points apart."
        )
    )
    return "\n".join([*rows, "", *([rerun, ""] if rerun else []), _from_report(root)])


_EQ39_MEANINGLESS = 0.5  # eq. 39 is a linearization: flagged when it is this share or more off the measured K_eff


def large_displacement_table(root: Path) -> str:
    """docs/results.md: planar3r's K_eff = F/Δx for growing loads, without and with eq. 41, beside eq. 39 (the
    ``large`` experiment of docs/report/report.json)."""
    lg = _load(root, "docs/report/report.json")["planar3r"]["large"]
    rows = ["| target Δx | K_eff without correction | eq. 39 | K_eff with eq. 41 |", "| --- | --- | --- | --- |"]

    def unsettled(row: dict[str, Any]) -> str:
        return "" if row.get("settled", True) else " (not settled)"

    targets = sorted({row["displacement_target"] for row in lg["rows"]})
    for target in targets:
        un = next(x for x in lg["rows"] if not x["correction"] and x["displacement_target"] == target)
        co = next(x for x in lg["rows"] if x["correction"] and x["displacement_target"] == target)
        eq39 = f"{un['K_eq39']:.1f}"
        if abs(un["K_eq39"] / un["K_eff"] - 1) >= _EQ39_MEANINGLESS:
            joint = max(range(len(un["dtheta"])), key=lambda j: abs(un["dtheta"][j]))
            eq39 += f" (linearization meaningless: joint {joint} (0-based) moved {abs(un['dtheta'][joint]):.1f} rad)"
        rows.append(
            f"| {_length(target)} | {un['K_eff']:.1f} ({_signed_pct(un['error'], 1)}){unsettled(un)} "
            f"| {eq39} | {co['K_eff']:.1f} ({_signed_pct(co['error'])}){unsettled(co)} |"
        )
    for skip in lg["skipped"]:
        rows.append(
            f"| {_length(skip['displacement_target'])} | not run: joint {skip['joint']} would need "
            f"{_pct(skip['torque_share'], 0)} of its torque limit | | |"
        )
    return "\n".join([*rows, "", f"*K_x = {lg['K_desired']:g} N/m along {lg['axis']}. " + _from_report(root)[1:]])


def posture_table(root: Path) -> str:
    """docs/results.md: planar3r's postures from `dic optimize-posture` (both objectives) with their coupling
    index and predicted PD-only error, and the stiffness measured at those the report measured (``posture``,
    ``static`` and ``static_optimized`` of docs/report/report.json)."""
    r = _load(root, "docs/report/report.json")["planar3r"]
    measured = {tuple(r[key]["q0"]): r[key] for key in ("static", "static_optimized")}
    po = r["posture"]
    postures = [
        (
            "q0 = " + _tuple(po["pd-error"]["q_before"]),
            po["pd-error"]["q_before"],
            po["pd-error"]["coupling_before"],
            po["pd-error"]["pd_error_before"],
        ),
        (
            "least PD-only error: " + _tuple(po["pd-error"]["q_after"], ".4f"),
            po["pd-error"]["q_after"],
            po["pd-error"]["coupling_after"],
            po["pd-error"]["pd_error_after"],
        ),
        (
            "least coupling (the paper's criterion): " + _tuple(po["coupling"]["q_after"], ".4f"),
            po["coupling"]["q_after"],
            po["coupling"]["coupling_after"],
            po["coupling"]["pd_error_after"],
        ),
    ]
    rows = [
        "| posture | coupling index ‖offdiag K_θ‖/‖K_θ‖ | PD-only error, predicted | measured without decoupler "
        "| measured with decoupler |",
        "| --- | --- | --- | --- | --- |",
    ]
    for label, q, coupling, predicted in postures:
        st = measured.get(tuple(q))
        cells = (
            ("not measured by `dic report`",) * 2
            if st is None
            else (_pct(st["without_decoupler"]["error_vs_desired"], 1), _pct(st["with_decoupler"]["error_vs_desired"]))
        )
        rows.append(f"| {label} | {coupling:.3f} | {100 * predicted:,.1f} % | {cells[0]} | {cells[1]} |")
    return "\n".join([*rows, "", _from_report(root)])


def path_table(root: Path) -> str:
    """docs/results.md: planar3r following a line and a circle, its tracking error and its stiffness along the
    way (``path_line`` and ``path_circle`` of docs/report/report.json)."""
    r = _load(root, "docs/report/report.json")["planar3r"]
    rows = [
        "| path | velocity feed-forward | tracking RMS / max | K_x error along it, with decoupler (mean / max) "
        "| without decoupler: K_x | without, vs PD-only prediction (mean / max) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for key in ("path_line", "path_circle"):
        p = r[key]
        low, high = p["without_decoupler_K_x_range"]
        w, wo = p["with_decoupler_K_x_rel_error"], p["without_decoupler_vs_prediction_rel_error"]
        rows.append(
            f"| {p['shape']} | {'on (default)' if p['feedforward'] else 'off'} "
            f"| {1e3 * p['tracking_rms_m']:.1f} / {1e3 * p['tracking_max_m']:.1f} mm "
            f"| {_pct(w['mean'], 1)} / {_pct(w['max'], 1)} | {low:,.0f} to {high:,.0f} N/m "
            f"| {_pct(wo['mean'], 1)} / {_pct(wo['max'], 1)} |"
        )
    return "\n".join([*rows, "", _from_report(root)])


def report_results_table(root: Path) -> str:
    """docs/results.md: the summary of docs/report/report.json, each arm's stiffness, step response with every
    peer hold and with inertia shaping, and large displacement."""
    report = _load(root, "docs/report/report.json")
    rows = [
        "| robot | K_eff vs K_x, with decoupler | without (vs K_x) | without vs PD-only prediction (compliance) "
        "| step RMS vs eq. 24, peer hold zero (paper) / first / second | with inertia shaping (held) "
        "| K_eff at the largest load, uncorrected / eq. 41 |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for arm, r in report.items():
        st = r["static"]
        rows.append(
            f"| {arm} | {_pct(st['with_decoupler']['error_vs_desired'])} "
            f"| {_pct(st['without_decoupler']['error_vs_desired'], 1)} "
            f"| {_pct(st['without_decoupler']['compliance_error_vs_pd_only_prediction'])} "
            f"| {_step(r['step'])} / {_step(r['step_foh'])} / {_step(r['step_soh'])} "
            f"| {_step(r['step_inertia'])} | {_large(r['large'])} |"
        )
    return "\n".join([*rows, "", _from_report(root)])


def redundancy_table(root: Path) -> str:
    """docs/results.md: each report arm's stiffness without the decoupler under the three redundancy choices
    (``static``, ``static_optimized``, ``static_nullspace`` of docs/report/report.json), the worst error with the
    decoupler among them, and how much the optimized posture lowers the error without it."""
    report = _load(root, "docs/report/report.json")
    keys = ("static", "static_optimized", "static_nullspace")
    rows = [
        "| robot | start posture, extra coordinate held | posture from `optimize-posture` (pd-error) "
        "| start posture, self-motion held in the nullspace (`--redundancy nullspace`) |",
        "| --- | --- | --- | --- |",
    ]
    for arm, r in report.items():
        ns = r["static_nullspace"]
        free = [c for c in r["static"]["task"] if c not in ns["task"]]  # a task coordinate the hold frees
        only = f" ({', '.join(ns['task'])} only: {', '.join(free)} is then free)" if free else ""
        rows.append(
            f"| {arm} | "
            + " | ".join(_pct(r[k]["without_decoupler"]["error_vs_desired"], 1) for k in keys)
            + f"{only} |"
        )
    worst = max(r[k]["with_decoupler"]["error_vs_desired"] for r in report.values() for k in keys)
    gains = [
        1
        - r["static_optimized"]["without_decoupler"]["error_vs_desired"]
        / r["static"]["without_decoupler"]["error_vs_desired"]
        for r in report.values()
    ]
    return "\n".join(
        [
            *rows,
            "",
            f"With the decoupler every choice is within {_pct(worst)} of K_x. The posture from "
            f"`optimize-posture` lowers the error without the decoupler by {_pct(min(gains), 1)} to "
            f"{_pct(max(gains), 1)} of it.",
            "",
            _from_report(root),
        ]
    )


def contact_table(root: Path) -> str:
    """docs/results.md: each arm pressed into a block with either split, the steady force against theory, the
    wrench estimate's error, the contact's delay margins and the approach (docs/contact/<arm>-<split>/results.json),
    beside each split's free-space peer-link margin predicted by the report (docs/report/report.json)."""
    from dicontrol.experiments.contact import SETTLE_BAND

    report = _load(root, "docs/report/report.json")
    folders = [
        (arm, split)
        for arm in ARMS
        for split in ("drive", "agent")
        if (root / f"docs/contact/{arm}-{split}/results.json").is_file()
    ]
    runs = [(arm, split, _load(root, f"docs/contact/{arm}-{split}/results.json")) for arm, split in folders]
    rows = [
        "| robot | split | with the decoupler: measured / theory | PD loops alone: measured / theory "
        "| estimate error | peer links' margin, measured / predicted (free space) | own links' margin |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]

    def force(f: dict[str, Any]) -> str:
        return f"{f['force_measured_n']:.3f} / {f['force_predicted_n']:.3f} N ({_signed_pct(f['relative_error'])})"

    def ms(x: float | None) -> str:
        return "none" if x is None else f"{1e3 * x:.0f}"

    def margin(m: dict[str, Any] | None) -> str:
        if m is None:
            return "no link"
        if m["measured_s"] is None and m["predicted_s"] is None:
            return f"none up to {ms(m['max_delay_s'])} ms, both"
        return f"{ms(m['measured_s'])} / {ms(m['predicted_s'])} ms"

    for arm, split, c in runs:
        margins = {m["link"]: m for m in c["margins"]}
        estimate = max(abs(c[mode]["estimate_error_n"]) for mode in ("decoupler", "pd_only"))
        free = report[arm]["splits"]["splits"][split]["delay_margin"]["angle"]["predicted_s"] if arm in report else None
        rows.append(
            f"| {arm} | {split} | {force(c['decoupler'])} | {force(c['pd_only'])} "
            f"| {'< 1 mN' if estimate < 1e-3 else f'{1e3 * estimate:.0f} mN'} "
            f"| {margin(margins.get('angle'))} ({ms(free)} ms) | {margin(margins.get('local'))} |"
        )
    approach = [c["decoupler"] for _, _, c in runs]
    touched = [a["touch_s"] for a in approach if a["touch_s"] is not None]
    peaks = [a["peak_over_steady"] for a in approach if a["peak_over_steady"] is not None]
    settled = [a["settle_s"] for a in approach]
    bounces = sum(a["bounces"] for a in approach)
    said = (
        f"With the decoupler every approach touched after {min(touched):.2f} to {max(touched):.2f} s, "
        + ("without a bounce" if bounces == 0 else f"with {bounces} bounces in all")
        + f"; its peak force was {min(peaks):.2f} to {max(peaks):.2f} times the steady one, and the force stayed "
        f"within {_pct(SETTLE_BAND, 0)} of it from "
        + (f"{max(settled):.2f} s on." if None not in settled else "when it settled (not every run settled).")
    )
    commits = sorted({_run_commit(root, f"docs/contact/{arm}-{split}") for arm, split in folders})
    return "\n".join(
        [
            *rows,
            "",
            said,
            "",
            f"*From docs/contact/<robot>-<split>/results.json (`dic experiment contact "
            f"--robot R --pd-loop S`, on {', '.join(commits)}); the free-space margins in parentheses from "
            f"the splits section of docs/report/report.json (`dic report` on "
            f"{_run_commit(root, 'docs/report')}).*",
        ]
    )


BLOCKS: dict[str, Callable[[Path], str]] = {
    "contact-table": contact_table,
    "impaired-step-table": impaired_step_table,
    "large-displacement-table": large_displacement_table,
    "margins-table": margins_table,
    "path-table": path_table,
    "posture-table": posture_table,
    "redundancy-table": redundancy_table,
    "report-results-table": report_results_table,
    "report-run": report_run,
    "report-summary": report_summary,
    "splits-summary": splits_summary,
    "static-stiffness-table": static_stiffness_table,
    "step-holds-table": step_holds_table,
    "study-summary": study_summary,
    **performance_blocks.BLOCKS,
    **theory_blocks.BLOCKS,
    **security_blocks.BLOCKS,
}
BLOCKS_WITH_ARGUMENT = {**performance_blocks.BLOCKS_WITH_ARGUMENT, **arm_blocks.BLOCKS_WITH_ARGUMENT}


def pages(root: Path) -> list[Path]:
    """The pages that may hold rendered blocks: README.md and docs/*.md."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def render_text(text: str, root: Path, where: str = "page") -> str:
    """``text`` with every block rendered again (DicError naming an unknown block)."""

    def one(m: re.Match[str]) -> str:
        name, arg = m.group("name"), m.group("arg")
        if name in BLOCKS_WITH_ARGUMENT:
            if arg is None:
                raise DicError(f"{where}: the rendered block {name!r} needs its file's folder: dic:render {name} DIR")
            body = BLOCKS_WITH_ARGUMENT[name](root, arg)
        elif name in BLOCKS:
            if arg is not None:
                raise DicError(f"{where}: the rendered block {name!r} takes no argument, got {arg!r}")
            body = BLOCKS[name](root)
        else:
            known = ", ".join(sorted([*BLOCKS, *BLOCKS_WITH_ARGUMENT]))
            raise DicError(f"{where}: unknown rendered block {name!r}; known: {known}")
        return m.group(1) + body.rstrip("\n") + "\n" + m.group(5)

    return BLOCK.sub(one, text)


def stale(root: Path) -> list[str]:
    """The pages whose blocks differ from their rendering, by path relative to ``root``."""
    return [str(p.relative_to(root)) for p in pages(root) if render_text(p.read_text(), root, str(p)) != p.read_text()]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dicontrol.pages.render", description=__doc__.split("\n")[0])
    parser.add_argument("--root", type=Path, default=Path("."), help="the repository (default: here)")
    parser.add_argument("--check", action="store_true", help="say which pages are stale; write nothing")
    args = parser.parse_args(argv)
    if args.check:
        old = stale(args.root)
        for name in old:
            print(f"stale: {name}", file=sys.stderr)
        return 1 if old else 0
    for page in pages(args.root):
        text = page.read_text()
        new = render_text(text, args.root, str(page))
        if new != text:
            page.write_text(new)
            print(f"rendered {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
