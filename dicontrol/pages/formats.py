"""What every rendered block shares: reading a committed result file, the commit it ran on, and the number
formats of the pages."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from dicontrol.common.errors import DicError


def load(root: Path, rel: str) -> Any:
    """The JSON file ``rel`` (relative to the repository ``root``); DicError naming it if it cannot be read."""
    path = root / rel
    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise DicError(f"a page quotes {rel}, which cannot be read: {exc.strerror or exc}") from None


def run_commit(root: Path, folder: str) -> str:
    """The commit a report folder's results ran on (its run.json), or "an unrecorded commit"."""
    run = root / folder / "run.json"
    return (
        json.loads(run.read_text()).get("commit") or "an unrecorded commit" if run.is_file() else "an unrecorded commit"
    )


def pct(x: float, digits: int = 2) -> str:
    """A fraction as a percentage, with a typographic minus: 0.0123 -> "1.23 %"."""
    return f"{100 * x:.{digits}f} %".replace("-", "−")


def ms(seconds: float | None) -> str:
    """A duration [s] in whole milliseconds, "none" for None: 0.061 -> "61"."""
    return "none" if seconds is None else f"{1e3 * seconds:.0f}"


def rms(st: dict[str, Any]) -> float:
    """A step response's RMS error along its step's axis, relative to the steady-state displacement."""
    return float(st["rms_error_relative"][st["axis"]])


def step(st: dict[str, Any]) -> str:
    """A step response's RMS error as a percentage."""
    return pct(rms(st))


def large(lg: dict[str, Any]) -> str:
    """The large-displacement error at the largest load, uncorrected / with eq. 41, and where it did not settle."""
    biggest = max(row["displacement_target"] for row in lg["rows"])
    un = next(x for x in lg["rows"] if not x["correction"] and x["displacement_target"] == biggest)
    co = next(x for x in lg["rows"] if x["correction"] and x["displacement_target"] == biggest)
    from dicontrol.experiments.large_displacement import row_note

    notes = {row_note(un), row_note(co)} - {""}
    note = " (after a safe stop)" if " (after a safe stop)" in notes else "".join(notes)
    return f"{pct(un['error'])} / {pct(co['error'])} at {100 * biggest:g} cm{note}"
