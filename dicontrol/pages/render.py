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

BLOCK = re.compile(r"(<!-- dic:render (?P<name>[a-z0-9-]+) -->\n)(?P<body>.*?)(<!-- /dic:render -->)", re.S)
ARMS = ("planar3r", "grla", "panda")


def _load(root: Path, rel: str) -> Any:
    path = root / rel
    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise DicError(f"a page quotes {rel}, which cannot be read: {exc.strerror or exc}") from None


def _run_commit(root: Path, folder: str) -> str:
    """The commit a report folder's results ran on (its run.json), or "an unrecorded commit"."""
    run = root / folder / "run.json"
    return json.loads(run.read_text()).get("commit") or "an unrecorded commit" if run.is_file() \
        else "an unrecorded commit"


def _pct(x: float, digits: int = 2) -> str:
    return f"{100 * x:.{digits}f} %".replace("-", "−")


def _step(st: dict[str, Any]) -> str:
    return _pct(st["rms_error_relative"][st["axis"]])


def _large(lg: dict[str, Any]) -> str:
    biggest = max(row["displacement_target"] for row in lg["rows"])
    un = next(x for x in lg["rows"] if not x["correction"] and x["displacement_target"] == biggest)
    co = next(x for x in lg["rows"] if x["correction"] and x["displacement_target"] == biggest)
    settled = un.get("settled", True) and co.get("settled", True)
    return f"{_pct(un['error'])} / {_pct(co['error'])} at {100 * biggest:g} cm" + ("" if settled else
                                                                                 " (not settled)")


def report_summary(root: Path) -> str:
    """README's results table: every report arm's stiffness, step response and large displacement."""
    report = _load(root, "docs/report/report.json")
    rows = ["| robot | static, with decoupler | without | step, held decoupler (paper) / second-order peer "
            "extrapolation | K_eff at the largest load, uncorrected / eq. 41 |",
            "| --- | --- | --- | --- | --- |"]
    for arm, r in report.items():
        rows.append(f"| {arm} | {_pct(r['static']['with_decoupler']['error_vs_desired'])} "
                    f"| {_pct(r['static']['without_decoupler']['error_vs_desired'], 0)} "
                    f"| {_step(r['step'])} / {_step(r['step_soh'])} | {_large(r['large'])} |")
    ur5 = root / "docs/report-ur5/report.json"
    if ur5.is_file():
        r = json.loads(ur5.read_text())["ur5"]
        on = _run_commit(root, "docs/report-ur5")
        rows.append(f"| ur5, imported from its URDF ([its report](docs/report-ur5/report.md), on {on}) "
                    f"| {_pct(r['static']['with_decoupler']['error_vs_desired'])} "
                    f"| {_pct(r['static']['without_decoupler']['error_vs_desired'], 0)} "
                    f"| {_step(r['step'])} / {_step(r['step_soh'])} | {_large(r['large'])} |")
    return "\n".join([*rows, "", f"*From docs/report/report.json (`dic report` on {_run_commit(root, 'docs/report')}"
                                 "; the whole report, with every figure: "
                                 "[docs/report/report.md](docs/report/report.md)).*"])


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
        return lambda r: (f"{ms(r['delay_margin'][link]['measured_s'])} ({ms(r['delay_margin'][link]['predicted_s'])})"
                          " ms")

    rows = ["| | " + " | ".join(f"{a}: `agent` / `drive`" for a in arms) + " |",
            "| --- |" + " --- |" * len(arms),
            "| real time, late command periods | " + both(lambda r: _pct(r["realtime"]["late_share"] or 0, 3)) + " |",
            "| step, held decoupler / second-order peers | "
            + both(lambda r: f"{_pct(r['step_rms_relative'])}, {_pct(r['step_second_order_rms_relative'])}") + " |",
            "| delay margin of the peer links, measured (predicted) | " + both(margin("angle")) + " |",
            "| delay margin of a joint's own links, measured (predicted) | " + both(margin("local")) + " |"]
    return "\n".join([*rows, "", "*From the splits section of docs/report/report.json (`dic report` on "
                                 f"{_run_commit(root, 'docs/report')}; each split's real-time run lasts 20 s).*"])


def study_summary(root: Path) -> str:
    """docs/studies.md: the committed delay grid's size, wall time and the model's agreement."""
    import csv

    folder = root / "docs/studies/delay-grid"
    with open(folder / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    run = json.loads((folder / "run.json").read_text()) if (folder / "run.json").is_file() else {}
    nominal = [r for r in rows if r["nominal_prediction"] == "true" and r["stable"] == "true"
               and r["rms_error_predicted"]]
    rel = sorted(abs(float(r["rms_error_predicted"]) - float(r["rms_error"])) / float(r["rms_error"])
                 for r in nominal)
    commits = sorted({r["commit"] for r in rows})
    wall = "" if not run else f" in {run['wall_s'] / 60:.1f} min of wall time" + (
        f" with {run['workers']} worker processes" if run.get("workers") else "")
    within = sum(x <= 0.10 for x in rel)
    return (f"{len(rows)} points{wall} (docs/studies/delay-grid/results.csv, on {', '.join(commits)}). On the "
            f"{len(nominal)} points with fixed delays only that stayed bounded, the linear model's RMS is within "
            f"10 % of the measured one on {within}, and at most {_pct(rel[-1], 1)} off "
            f"(median {_pct(rel[len(rel) // 2], 1)}).")


def report_run(root: Path) -> str:
    """docs/performance.md: how long the committed report took, on which commit, with how many workers."""
    if not (root / "docs/report/run.json").is_file():
        return "The committed report has no record of its run (docs/report/run.json): its time is not known."
    run = _load(root, "docs/report/run.json")
    workers = f"{run['jobs']} worker processes" if run.get("jobs") else "one worker process per core"
    return (f"The committed report (docs/report/, arms {', '.join(run['robots'])}) took "
            f"{run['wall_s'] / 60:.1f} min of wall time on commit {run['commit']}, its lockstep experiments on a "
            f"local Dask cluster ({workers}), its real-time ones alone afterwards (docs/report/run.json).")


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
            diff = (f"{100 * m['relative_difference']:+.1f} %".replace("-", "−") if m["resolved"]
                    and m["relative_difference"] is not None else "not resolved (one step)")
            rows.append(f"| {arm} | {what[link]} | {ms(m['predicted_margin_s'])} | {ms(m['measured_margin_s'])} "
                        f"| {diff} |")
    return "\n".join([*rows, "", _from_report(root)])


def impaired_step_table(root: Path) -> str:
    """docs/robustness.md: the step response of each report arm unimpaired and under the typical impairment."""
    report = _load(root, "docs/report/report.json")
    rows = ["| robot | held decoupler (the paper) | `--peer-hold second` |", "| --- | --- | --- |"]
    for arm, r in report.items():
        rows.append(f"| {arm} | {_step(r['step'])} → {_step(r['step_impaired'])} "
                    f"| {_step(r['step_soh'])} → {_step(r['step_impaired_soh'])} |")
    return "\n".join([*rows, "", _from_report(root)])


BLOCKS: dict[str, Callable[[Path], str]] = {
    "impaired-step-table": impaired_step_table,
    "margins-table": margins_table,
    "report-run": report_run,
    "report-summary": report_summary,
    "splits-summary": splits_summary,
    "study-summary": study_summary,
}


def pages(root: Path) -> list[Path]:
    """The pages that may hold rendered blocks: README.md and docs/*.md."""
    return [root / "README.md", *sorted((root / "docs").glob("*.md"))]


def render_text(text: str, root: Path, where: str = "page") -> str:
    """``text`` with every block rendered again (DicError naming an unknown block)."""
    def one(m: re.Match[str]) -> str:
        name = m.group("name")
        if name not in BLOCKS:
            raise DicError(f"{where}: unknown rendered block {name!r}; known: {', '.join(BLOCKS)}")
        return m.group(1) + BLOCKS[name](root).rstrip("\n") + "\n" + m.group(4)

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
