"""Running a study's points on the cluster (dicontrol/cluster/engine.py), with a progress line."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Iterable
from typing import Any

from dicontrol.cluster.engine import Workers, run_on_cluster
from dicontrol.studies.point_run import PointResult, PointTask, run_point


class Progress:
    """One line on stderr: points done of the total, failures, and the time left at the rate so far."""

    def __init__(self, total: int, already: int, stream: Any = None, label: str = "study") -> None:
        self.total, self.done, self.failed = total, already, 0
        self.label = label
        self.first = already
        self.stream = stream or sys.stderr
        self.start = time.monotonic()
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.last_line = 0.0

    def advance(self, result: PointResult) -> None:
        self.done += 1
        self.failed += int(result.error is not None)
        self.show()

    def line(self) -> str:
        width = 30
        filled = round(width * self.done / self.total) if self.total else width
        ran = self.done - self.first
        elapsed = time.monotonic() - self.start
        left = (self.total - self.done) * elapsed / ran if ran else None
        eta = "" if left is None else f", {int(left // 60)}:{int(left % 60):02d} left"
        fails = f", {self.failed} failed" if self.failed else ""
        return f"{self.label}: [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} points{fails}{eta}"

    def show(self, final: bool = False) -> None:
        now = time.monotonic()
        if self.tty:
            print("\r" + self.line(), end="\n" if final else "", file=self.stream, flush=True)
        elif final or now - self.last_line > 5.0 or self.done == self.total:
            print(self.line(), file=self.stream, flush=True)
            self.last_line = now


def run_tasks(
    tasks: Iterable[PointTask],
    robot: str,
    on_result: Callable[[PointResult], None],
    jobs: int | None = None,
    cluster: str | None = None,
    progress: Progress | None = None,
) -> Workers:
    """Run study points on a Dask cluster, calling ``on_result`` (in this thread) as each finishes; see
    ``run_on_cluster``."""
    points = list(tasks)

    def done(_: PointTask, result: PointResult) -> None:
        on_result(result)
        if progress is not None:
            progress.advance(result)

    return run_on_cluster(
        run_point, points, [robot], done, jobs=jobs, cluster=cluster, names=[f"dic-point-{t.key}" for t in points]
    )
