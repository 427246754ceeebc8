"""A process's resident memory, from /proc (the fuzzing campaign and the soak report it)."""

from __future__ import annotations

from pathlib import Path


def rss_mb(pid: int) -> float | None:
    """Resident memory of process ``pid`` [MB], or None once it is gone (or where /proc has no such file)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    except (OSError, ValueError, IndexError):
        return None
    return None
