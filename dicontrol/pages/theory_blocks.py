"""docs/theory.md's rendered blocks: each report arm's delay margins with either split, the model's onset beside
the measured one, from the splits section of docs/report/report.json."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from dicontrol.common.errors import DicError
from dicontrol.pages.formats import load, ms, run_commit

LINKS = {"angle": "angle (every peer link)", "local": "local (each joint's own sense and cmd)"}


def split_margins_table(root: Path) -> str:
    """Per report arm and link class: the predicted and the measured onset with `agent` and with `drive`."""
    report = load(root, "docs/report/report.json")
    arms = [a for a, r in report.items() if "splits" in r]  # in the report's order
    if not arms:
        raise DicError("docs/report/report.json has no splits section: run `dic report --out docs/report`")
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


BLOCKS: dict[str, Callable[[Path], str]] = {"split-margins-table": split_margins_table}
