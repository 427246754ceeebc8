"""Loop statistics as ros2_control and libfranka report them: period, jitter, compute time, misses."""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

WINDOW = 20_000  # loop iterations kept for the percentiles


def _summary(values: deque[float], scale: float = 1e6) -> dict[str, float | None]:
    """p50, p99 and max over the window kept (the last WINDOW iterations)."""
    if not values:
        return {"p50": None, "p99": None, "max": None}
    a = np.fromiter(values, dtype=float) * scale
    return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99)), "max": float(a.max())}


@dataclass
class LoopStats:
    """Timing of one part's loop; periods and compute times in seconds, reported in microseconds.

    Attributes:
        period_s: Nominal loop period [s] (None: event-driven, no nominal period).
    """

    period_s: float | None = None
    periods: deque[float] = field(default_factory=lambda: deque(maxlen=WINDOW))
    computes: deque[float] = field(default_factory=lambda: deque(maxlen=WINDOW))
    iterations: int = 0
    deadline_misses: int = 0
    max_period_s: float = 0.0  # over the whole run, not only the window
    max_compute_s: float = 0.0
    _last_start: float | None = None
    # The driver records while a queryable thread may take a snapshot: deques must not change mid-copy.
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def record(self, start_s: float, compute_s: float) -> None:
        """One iteration that started at ``start_s`` (monotonic [s]) and computed for ``compute_s`` [s]."""
        with self.lock:
            self._record(start_s, compute_s)

    def _record(self, start_s: float, compute_s: float) -> None:
        if self._last_start is not None:
            period = start_s - self._last_start
            self.periods.append(period)
            self.max_period_s = max(self.max_period_s, period)
            if self.period_s is not None and period > 1.5 * self.period_s:
                self.deadline_misses += 1
        self._last_start = start_s
        self.computes.append(compute_s)
        self.max_compute_s = max(self.max_compute_s, compute_s)
        self.iterations += 1

    def snapshot(self) -> dict[str, Any]:
        with self.lock:
            periods, computes = deque(self.periods), deque(self.computes)
            iterations, misses = self.iterations, self.deadline_misses
            max_period, max_compute = self.max_period_s, self.max_compute_s
        jitter: dict[str, float | None] = {"p50": None, "p99": None, "max": None}
        if self.period_s is not None and periods:
            jitter = _summary(deque(abs(p - self.period_s) for p in periods))
        return {
            "iterations": iterations,
            "period_us": _summary(periods),
            "jitter_us": jitter,
            "compute_us": _summary(computes),
            "deadline_misses": misses,
            "window": WINDOW,
            "max_period_us_run": max_period * 1e6 if periods else None,
            "max_compute_us_run": max_compute * 1e6 if iterations else None,
            "nominal_period_us": None if self.period_s is None else self.period_s * 1e6,
        }
