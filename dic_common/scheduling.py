"""Real-time scheduling and CPU affinity for a part, where the OS allows it, and a word where it does not."""

from __future__ import annotations

import logging
import os

from dic_common.errors import ConfigError

log = logging.getLogger("dic.scheduling")


def parse_cpus(text: str) -> tuple[int, ...]:
    """'0', '0,1' or '0-3' -> CPU indices; ConfigError naming the CPUs this machine has otherwise."""
    have = sorted(os.sched_getaffinity(0))
    cpus: list[int] = []
    try:
        for part in text.split(","):
            if "-" in part:
                a, b = part.split("-", 1)
                cpus.extend(range(int(a), int(b) + 1))
            else:
                cpus.append(int(part))
    except ValueError:
        raise ConfigError(f"--cpus must be CPU indices like 0,1 or 0-1, got {text!r}") from None
    bad = [c for c in cpus if c not in have]
    if not cpus or bad:
        raise ConfigError(f"--cpus {text!r}: CPUs {bad or cpus} are not available; this machine has {have}")
    return tuple(cpus)


def apply_scheduling(part: str, rt_priority: int | None, cpus: tuple[int, ...] | None) -> dict[str, object]:
    """Ask for SCHED_FIFO at ``rt_priority`` and pin to ``cpus``; return what was granted (and why not)."""
    granted: dict[str, object] = {"rt_priority": None, "cpus": sorted(os.sched_getaffinity(0))}
    if cpus:
        try:
            os.sched_setaffinity(0, cpus)
            granted["cpus"] = sorted(cpus)
        except OSError as exc:
            granted["cpus_refused"] = str(exc)
            log.warning("%s: CPU affinity %s refused by the OS (%s); running on %s", part, list(cpus), exc,
                        granted["cpus"])
    if rt_priority is not None:
        if not 1 <= rt_priority <= 99:
            raise ConfigError(f"--rt-priority must be a SCHED_FIFO priority 1..99, got {rt_priority}")
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
            granted["rt_priority"] = rt_priority
        except (OSError, AttributeError) as exc:
            granted["rt_refused"] = str(exc)
            log.warning("%s: SCHED_FIFO priority %d refused by the OS (%s); running with normal scheduling. "
                        "It needs root or CAP_SYS_NICE (and an RT budget: /proc/sys/kernel/sched_rt_runtime_us)",
                        part, rt_priority, exc)
    return granted
