"""`--pd-loop auto`, the command line's default: where each joint's PD loop runs, chosen for the machine at hand.

Lockstep results must not depend on the machine, so lockstep always takes the agent split. In real time the agent
split wakes every agent and the plant every control step: it is chosen only where the cores this process may use
give one to each of them; otherwise each joint's loop runs in its drive (the paper's own split), and the agents
compute once a decoupler period.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

AUTO = "auto"
CGROUP_CPU_MAX = Path("/sys/fs/cgroup/cpu.max")  # cgroup v2: "QUOTA PERIOD" [us], or "max PERIOD"


def choose_pd_loop(mode: str, joints: int, cores: int) -> tuple[str, str]:
    """The split for a run in ``mode`` ("lockstep" or "realtime") of an arm of ``joints`` joints on ``cores`` usable
    cores, and why (a sentence for the log)."""
    if mode != "realtime":
        return "agent", "lockstep: the agent split, whatever the machine (lockstep results do not depend on it)"
    busy = joints + 1  # every agent and the plant, each woken every control step with the agent split
    if cores >= busy:
        return "agent", f"real time with {cores} usable cores for the {busy} processes woken every control step"
    return "drive", (
        f"real time with {cores} usable core(s) for the {busy} processes the agent split wakes every control step: "
        "each joint's loop in its drive"
    )


def quota_cores(cpu_max: str) -> int | None:
    """The cores a cgroup v2 ``cpu.max`` line allows ("200000 100000" -> 2, rounded up), None for no quota."""
    parts = cpu_max.split()
    if len(parts) != 2 or parts[0] == "max":
        return None
    try:
        quota, period = int(parts[0]), int(parts[1])
    except ValueError:
        return None
    return max(1, math.ceil(quota / period)) if quota > 0 and period > 0 else None


def usable_cores() -> int:
    """The cores this process may use: its affinity, and its cgroup's CPU quota where one is set (not
    os.cpu_count(), which counts the machine's)."""
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cores = os.cpu_count() or 1
    try:
        quota = quota_cores(CGROUP_CPU_MAX.read_text())
    except OSError:
        quota = None
    return max(1, min(cores, quota) if quota is not None else cores)
