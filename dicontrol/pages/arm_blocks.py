"""docs/arms.md's rendered blocks: an imported arm's whole report, from the folder its `dic report` wrote."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from dicontrol.common.errors import DicError
from dicontrol.pages.formats import large, load, ms, pct, run_commit, step


def imported_report_table(root: Path, folder: str) -> str:
    """The one arm of ``folder``/report.json (a `dic report --robots arms/N.yaml`): stiffness, steps, the large
    load, the delay margins of both splits and their real-time late share."""
    report = load(root, f"{folder}/report.json")
    if len(report) != 1:
        raise DicError(f"{folder}/report.json holds {len(report)} arms; this block renders a report of one")
    ((arm, r),) = report.items()
    sp = r["splits"]["splits"]

    def margin(link: str) -> str:
        m = r[f"margin_{link}"]
        d = sp["drive"]["delay_margin"][link]
        return (
            f"{ms(m['predicted_margin_s'])} / {ms(m['measured_margin_s'])} ms "
            f"(`drive`: {ms(d['predicted_s'])} / {ms(d['measured_s'])} ms)"
        )

    st = r["static"]
    rows: list[tuple[str, Callable[[], str]]] = [
        (
            "static stiffness, with the decoupler / without / without against the PD-only prediction (compliance)",
            lambda: (
                f"{pct(st['with_decoupler']['error_vs_desired'])} / "
                f"{pct(st['without_decoupler']['error_vs_desired'], 0)} / "
                f"{pct(st['without_decoupler']['compliance_error_vs_pd_only_prediction'])}"
            ),
        ),
        (
            "step response against eq. 24, held decoupler / second-order peer extrapolation (target 3 %)",
            lambda: f"{step(r['step'])} / {step(r['step_soh'])}",
        ),
        ("with inertia shaping", lambda: step(r["step_inertia"])),
        ("K_eff at the largest load, uncorrected / eq. 41", lambda: large(r["large"])),
        ("delay margin of the peer links, predicted / measured", lambda: margin("angle")),
        ("delay margin of a joint's own links, predicted / measured", lambda: margin("local")),
        (
            "real time, late command periods, `agent` / `drive`",
            lambda: (
                f"{pct(sp['agent']['realtime']['late_share'] or 0, 1)} / "
                f"{pct(sp['drive']['realtime']['late_share'] or 0, 3)}"
            ),
        ),
    ]
    lines = [f"| | {arm} (imported) |", "| --- | --- |", *(f"| {label} | {fmt()} |" for label, fmt in rows)]
    return "\n".join(
        [
            *lines,
            "",
            f"*From {folder}/report.json (`dic report` on {run_commit(root, folder)}; every figure in "
            f"[its report]({Path(folder).relative_to('docs')}/report.md)).*",
        ]
    )


BLOCKS_WITH_ARGUMENT: dict[str, Callable[[Path, str], str]] = {"imported-report-table": imported_report_table}
