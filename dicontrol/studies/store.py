"""A study's finished points on disk: ``DIR/points/KEY.json``, one file per point, written as it finishes.

A point is found again by its key alone (StudyPoint.key: its configuration, parameters, arm model and code
version), so a rerun of the study, or of another study that shares points with it, runs only the missing
ones; changing the code changes every key.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from dicontrol.studies.point_run import PointResult


class PointStore:
    """The points of the folder ``root`` (created on the first write)."""

    def __init__(self, root: Path) -> None:
        self.folder = root / "points"

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def load(self, key: str) -> PointResult | None:
        """The stored result of ``key``, or None (none, or a file that does not read back: run it again)."""
        try:
            return PointResult.from_dict(json.loads(self.path(key).read_text()))
        except (OSError, ValueError, TypeError):
            return None

    def save(self, result: PointResult) -> None:
        """Write atomically: a study stopped mid-write leaves the previous file or none, never half of one."""
        self.folder.mkdir(parents=True, exist_ok=True)
        tmp = self.path(result.key).with_suffix(f".tmp{os.getpid()}")
        tmp.write_text(result.to_json())
        tmp.replace(self.path(result.key))
