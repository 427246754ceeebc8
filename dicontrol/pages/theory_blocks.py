"""docs/theory.md's rendered blocks (each report arm's delay margins with either split, the PD-only fit, the
steps with inertia shaping and with either split, the small displacements' error), all from
docs/report/report.json, and docs/security.md's fuzzing campaigns from docs/fuzz/*.json."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from dicontrol.common.errors import DicError
from dicontrol.pages.formats import load, ms, pct, run_commit, step

LINKS = {"angle": "angle (every peer link)", "local": "local (each joint's own sense and cmd)"}


def _split_arms(root: Path) -> tuple[dict[str, Any], list[str]]:
    """The committed report, and its arms that have a splits section in the report's order; DicError if none."""
    report = load(root, "docs/report/report.json")
    arms = [a for a, r in report.items() if "splits" in r]
    if not arms:
        raise DicError("docs/report/report.json has no splits section: run `dic report --out docs/report`")
    return report, arms


def split_margins_table(root: Path) -> str:
    """Per report arm and link class: the predicted and the measured onset with `agent` and with `drive`."""
    report, arms = _split_arms(root)
    lines = [
        "| robot | links | `agent`: predicted / measured onset | `drive`: predicted / measured onset |",
        "| --- | --- | --- | --- |",
    ]
    for arm in arms:
        sp = report[arm]["splits"]["splits"]
        for link, what in LINKS.items():
            cells = []
            for split in ("agent", "drive"):
                m = sp[split]["delay_margin"][link]
                cells.append(f"{ms(m['predicted_s'])} / {ms(m['measured_s'])} ms")
            lines.append(f"| {arm} | {what} | {cells[0]} | {cells[1]} |")
    return "\n".join(
        [
            *lines,
            "",
            "*From the splits section of docs/report/report.json (`dic report` on "
            f"{run_commit(root, 'docs/report')}; measured in process, lockstep, in whole steps of delay).*",
        ]
    )


def _signed(x: float) -> str:
    """A relative error with its sign, and none when it rounds to zero: "−1.47 %", "0.00 %"."""
    return pct(0.0) if round(100 * x, 2) == 0 else f"{100 * x:+.2f} %".replace("-", "−")


def _from_report(root: Path, what: str = "") -> str:
    return f"*From {what}docs/report/report.json (`dic report` on {run_commit(root, 'docs/report')}).*"


def pd_only_fit_table(root: Path) -> str:
    """docs/theory.md, judging the PD-only prediction: per report arm, the condition number of the PD-only tip
    stiffness and the static experiment's fit without the decoupler against that prediction, as a stiffness and
    as a scaled compliance (``static`` of docs/report/report.json)."""
    import numpy as np

    report = load(root, "docs/report/report.json")
    lines = [
        "| robot | cond(K_pd) | without the decoupler against the PD-only prediction: stiffness fit | compliance |",
        "| --- | --- | --- | --- |",
    ]
    for arm, r in report.items():
        st = r["static"]
        wo = st["without_decoupler"]
        cond = np.linalg.cond(np.array(st["K_pd_only_prediction"]))
        lines.append(
            f"| {arm} | {cond:.0f} | {pct(wo['error_vs_pd_only_prediction'])} "
            f"| {pct(wo['compliance_error_vs_pd_only_prediction'])} |"
        )
    return "\n".join([*lines, "", _from_report(root, "the static-stiffness experiment of ")])


def inertia_step_table(root: Path) -> str:
    """docs/theory.md, inertia shaping: per report arm, the step with the held decoupler unshaped and shaped with
    M_x the diagonal of the arm's own task inertia 𝒟 at the default acceleration filter (``step`` and
    ``step_inertia`` of docs/report/report.json), and whether each is within the step's tolerance."""
    import numpy as np

    report = load(root, "docs/report/report.json")
    lines = [
        "| robot | added M_x | unshaped | shaped | within this project's target, unshaped / shaped |",
        "| --- | --- | --- | --- | --- |",
    ]
    for arm, r in report.items():
        plain, shaped = r["step"], r["step_inertia"]
        scale = np.diag(shaped["added_inertia"]) / np.diag(shaped["cartesian_inertia"])
        added = (
            ("diag 𝒟" if np.isclose(scale[0], 1) else f"{scale[0]:g} × diag 𝒟")
            if np.allclose(scale, scale[0])
            else "diag(" + ", ".join(f"{x:g}" for x in np.diag(shaped["added_inertia"])) + ")"
        )
        met = " / ".join("yes" if s["passed"] else "no" for s in (plain, shaped))
        lines.append(
            f"| {arm} | {added} | {step(plain)} | {step(shaped)} | {met} (target {pct(shaped['tolerance'], 0)}) |"
        )
    filters = sorted({r["step_inertia"]["config"]["acceleration_filter_s"] for r in report.values()})
    said = (
        f"Held decoupler, acceleration filter {', '.join(f'{1e3 * f:g}' for f in filters)} ms; RMS along the step's "
        "axis against eq. 24 with 𝒟 + M_x (M_x = 0 unshaped), relative to the steady state."
    )
    return "\n".join([*lines, "", said, "", _from_report(root)])


def split_steps_table(root: Path) -> str:
    """docs/theory.md, the drive split: per report arm, the step against eq. 24 with either split, held decoupler
    and second-order peer extrapolation (the splits section of docs/report/report.json)."""
    report, arms = _split_arms(root)
    lines = [
        "| robot | `agent`: held / second order | `drive`: held / second order |",
        "| --- | --- | --- |",
    ]

    def cell(s: dict[str, Any]) -> str:
        second = s.get("step_second_order_rms_relative")
        return f"{pct(s['step_rms_relative'])} / {'–' if second is None else pct(second)}"

    for arm in arms:
        sp = report[arm]["splits"]["splits"]
        lines.append(f"| {arm} | {cell(sp['agent'])} | {cell(sp['drive'])} |")
    return "\n".join(
        [
            *lines,
            "",
            "*From the splits section of docs/report/report.json (`dic report` on "
            f"{run_commit(root, 'docs/report')}; RMS of the step's axis against eq. 24 over its window, "
            "relative to the steady state).*",
        ]
    )


def small_displacement_error(root: Path) -> str:
    """docs/theory.md, contact: planar3r's K_eff error at the large-displacement experiment's two smallest loads,
    without and with eq. 41 (``large`` of docs/report/report.json)."""
    lg = load(root, "docs/report/report.json")["planar3r"]["large"]
    targets = sorted({row["displacement_target"] for row in lg["rows"]})[:2]

    def at(correction: bool) -> str:
        rows = [
            next(x for x in lg["rows"] if x["correction"] is correction and x["displacement_target"] == t)
            for t in targets
        ]
        return " and ".join(f"{_signed(x['error'])} at {1e3 * x['displacement_target']:g} mm" for x in rows)

    return (
        f"In the report's large-displacement experiment (planar3r, loads along {lg['axis']}), K_eff is off by "
        f"{at(False)} without eq. 41, and by {at(True)} with it (docs/report/report.json, `dic report` on "
        f"{run_commit(root, 'docs/report')})."
    )


def fuzz_table(root: Path) -> str:
    """docs/security.md: every committed fuzzing campaign (docs/fuzz/*.json, one column each): what it sent, the
    refusals counted against those expected, the parts alive, the tip, and the parts' resident memory."""
    files = sorted((root / "docs" / "fuzz").glob("*.json"))
    if not files:
        raise DicError("docs/fuzz/ holds no campaign: run `dic fuzz --robot R --out DIR` and commit DIR/fuzz.json")
    runs = [(path, load(root, str(path.relative_to(root)))) for path in files]

    def sent(r: dict[str, Any]) -> str:
        return f"in {r['send_s']:.1f} s, while the arm ran {r['steps_during']:,} lockstep steps"

    def counted(r: dict[str, Any]) -> str:
        got, want = sum(r["counted"].values()), sum(r["expected"].values())
        off = f"; {len(r['mismatched'])} (part, key) pairs off" if r["mismatched"] else ""
        return f"{got:,} of {want:,} expected, on {len(r['expected'])} (part, key) pairs{off}"

    def alive(r: dict[str, Any]) -> str:
        parts = list(r["rss_mb"])
        agents = sum(p.startswith("agent") for p in parts)
        named = ", ".join([*(p for p in parts if not p.startswith("agent")), f"{agents} agents"])
        ok = r["checks"].get("every part alive", False)
        return f"{'all' if ok else 'not all of'} {len(parts)} ({named})" + (
            "" if not r["exited"] else f"; exited: {', '.join(sorted(r['exited']))}"
        )

    def tip(r: dict[str, Any]) -> str:
        bound = next((name for name in r["checks"] if name.startswith("tip moved")), None)
        said = {
            "no wrench applied at any step": "no wrench at any state step",
            "the orchestrator still distributes rows": "rows still distributed",
            "no dic set accepted": "no `dic set` taken",
        }
        held = [text if r["checks"].get(name) else f"not: {text}" for name, text in said.items()]
        within = f" ({bound.replace('tip moved less than', 'bound')})" if bound else ""
        return f"{1e6 * r['tip_moved_m']:.2f} µm{within}; " + "; ".join(held)

    def memory(r: dict[str, Any]) -> str:
        mb = {p: v for p, v in r["rss_mb"].items() if v["before"] is not None and v["after"] is not None}
        rise = [v["after"] - v["before"] for v in mb.values()]
        shown = ", ".join(
            f"{p} {mb[p]['before']:.0f} → {mb[p]['after']:.0f} MB" for p in ("router", "plant") if p in mb
        )
        return f"each part {min(rise):.0f} to {max(rise):.0f} MB more than before ({shown})"

    def roles(r: dict[str, Any]) -> str:
        by_role = r.get("roles") or {}
        if not by_role:
            return "– (one client, no credentials: the insecure profile)"
        owners = sum(1 for v in by_role.values() if v["owned"])
        asked = sorted(role for role, v in by_role.items() if v["set_answered"])
        return (
            f"each message sent under each of {len(by_role)} roles; {owners} own keys of theirs, and only their "
            f"messages were counted; `dic set` answered to {', '.join(asked) or 'none'} only"
        )

    def extras(r: dict[str, Any]) -> str:
        if not r.get("secure"):
            return "–"
        size = next((name for name in r["checks"] if "MB query" in name), "the oversized query")
        dup = r.get("duplicate_exit_codes") or {}
        return (
            f"{size.removesuffix(' lost no part')}: {r['oversized_query_answers'] or 'not every'} parts answered "
            f"after it; second orchestrator exit {dup.get('orchestrator')}, second plant exit {dup.get('plant')}"
        )

    rows: list[tuple[str, Callable[[dict[str, Any]], str]]] = [
        ("sent", sent),
        ("under", roles),
        ("refusals counted", counted),
        ("parts alive", alive),
        ("tip moved", tip),
        ("resident memory", memory),
        ("oversized query, duplicates", extras),
        ("passed", lambda r: "yes" if r["passed"] else "no"),
    ]
    head = [
        f"{r['robot']} ({r.get('pd_loop', 'agent')}), {r['messages']:,} messages, seed {r['seed']}"
        + (", secure" if r.get("secure") else "")
        for _, r in runs
    ]
    lines = [
        "| measure | " + " | ".join(head) + " |",
        "| --- |" + " --- |" * len(runs),
        *(f"| {label} | " + " | ".join(fmt(r) for _, r in runs) + " |" for label, fmt in rows),
    ]
    sources = "; ".join(
        f"{path.relative_to(root)}, " + (f"on {r['commit']}" if r.get("commit") else "its file records no commit")
        for path, r in runs
    )
    return "\n".join([*lines, "", f"*`dic fuzz --robot R --messages N --seed S` ({sources}).*"])


BLOCKS: dict[str, Callable[[Path], str]] = {
    "fuzz-table": fuzz_table,
    "inertia-step-table": inertia_step_table,
    "pd-only-fit-table": pd_only_fit_table,
    "small-displacement-error": small_displacement_error,
    "split-margins-table": split_margins_table,
    "split-steps-table": split_steps_table,
}
