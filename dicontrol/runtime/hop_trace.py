"""Timestamps at each hop of a step, for finding where a step's time goes (lockstep and real time).

Off unless the environment names a folder (``DIC_HOP_TRACE=DIR``, set by
``dic bench --hops``): then each part's driver marks events with the step they
belong to on the system-wide monotonic clock (CLOCK_MONOTONIC, comparable
between processes on one host), and the part writes ``DIR/<part>.npy`` on the
way out. A mark costs one clock read and one list append (well under 1 µs);
when tracing is off it is a no-op method call.

Events, in the order a step sees them:
    plant ``sense_start``  before publishing step k's sensing,
    plant ``sense_end``    after the last sensing put,
    agent ``sense_in``     its sensing for k handed to its driver (woken),
    agent ``cmd_out``      its command for k put,
    plant ``cmd_wake``     the driver woken by a command (k: the plant's step),
    plant ``cmds_in``      every command for k through,
    plant ``step_end``     step k integrated.

In real time the plant marks ``cmds_in`` when it wakes at a tick and takes the newest commands (k: the
step it integrates then), ``step_end`` after integrating, and ``sense_start``/``sense_end`` around
publishing the next step's sensing; an agent marks ``sense_in`` when it woke for the sensing it
computes on and ``cmd_out`` after its put (dicontrol/bench/hops.py, realtime_breakdown).
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

ENV = "DIC_HOP_TRACE"
EVENTS = ("sense_start", "sense_end", "sense_in", "cmd_out", "cmd_wake", "cmds_in", "step_end")
CODE = {name: i for i, name in enumerate(EVENTS)}
MAX_EVENTS = 2_000_000  # a cap so that a forgotten trace cannot grow without bound (about 50 MB)


class HopTrace:
    """One part's event log: rows of (event code, step, monotonic ns)."""

    def __init__(self, part: str, folder: Path | None) -> None:
        self.part, self.folder = part, folder
        self.rows: list[tuple[int, int, int]] = []
        self.enabled = folder is not None

    @classmethod
    def from_env(cls, part: str) -> HopTrace:
        folder = os.environ.get(ENV)
        return cls(part, Path(folder) if folder else None)

    def mark(self, event: str, k: int, at_ns: int | None = None) -> None:
        """Mark ``event`` of step k now, or at ``at_ns`` (monotonic ns) when it happened before k was known."""
        if self.enabled and len(self.rows) < MAX_EVENTS:
            self.rows.append((CODE[event], k, time.monotonic_ns() if at_ns is None else at_ns))

    def save(self) -> Path | None:
        """Write ``<folder>/<part>.npy`` (int64, shape (events, 3)); None when tracing is off."""
        if self.folder is None:
            return None
        self.folder.mkdir(parents=True, exist_ok=True)
        path = self.folder / f"{self.part}.npy"
        np.save(path, np.array(self.rows, dtype=np.int64).reshape(-1, 3))
        return path
