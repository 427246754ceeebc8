"""Scheduling for a part: real-time priority and CPU affinity where the OS allows them (and a word where it
does not), and, at normal priority, the two settings any process may take (docs/design.md, "Where a step's
time goes"):

- the agents run as SCHED_BATCH: a woken agent does not preempt the task on its core. Otherwise each of
  the plant's sensing puts wakes an agent that takes the plant's core at once, and the plant hands out
  the last joint's sensing only after the first agents have computed;
- the plant's timer slack is 1 ns instead of Linux's 50 µs, so that it wakes at its tick in real time.

``DIC_SCHED=normal`` leaves both as the OS has them (for comparisons).
"""

from __future__ import annotations

import ctypes
import logging
import os

from dicontrol.common.errors import ConfigError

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


PR_SET_TIMERSLACK = 29  # prctl(2)
TIMER_SLACK_NS = 1


def _normal_priority_settings(part: str) -> dict[str, object]:
    """SCHED_BATCH for an agent, a 1 ns timer slack for the plant; what was applied (or why not)."""
    asked = os.environ.get("DIC_SCHED")
    if asked == "normal":
        return {"policy": "normal (DIC_SCHED=normal)"}
    if asked:
        log.warning(
            "%s: DIC_SCHED=%r is not understood (only 'normal', which keeps the OS's scheduling); taking the defaults",
            part,
            asked,
        )
    if part.startswith("agent"):
        try:
            os.sched_setscheduler(0, os.SCHED_BATCH, os.sched_param(0))
        except (OSError, AttributeError) as exc:
            return {"policy": "normal", "batch_refused": str(exc)}
        return {"policy": "batch"}
    if part == "plant":
        try:
            zero = ctypes.c_ulong(0)
            if (
                ctypes.CDLL(None, use_errno=True).prctl(
                    ctypes.c_int(PR_SET_TIMERSLACK), ctypes.c_ulong(TIMER_SLACK_NS), zero, zero, zero
                )
                != 0
            ):
                return {"policy": "normal", "timer_slack_refused": os.strerror(ctypes.get_errno())}
        except (OSError, AttributeError, TypeError) as exc:  # no prctl (not Linux), or no C library by that name
            return {"policy": "normal", "timer_slack_refused": str(exc)}
        return {"policy": "normal", "timer_slack_ns": TIMER_SLACK_NS}
    return {"policy": "normal"}


def apply_scheduling(part: str, rt_priority: int | None, cpus: tuple[int, ...] | None) -> dict[str, object]:
    """Ask for SCHED_FIFO at ``rt_priority`` (else the normal-priority settings above) and pin to ``cpus``;
    return what was granted (and why not)."""
    granted: dict[str, object] = {"rt_priority": None, "cpus": sorted(os.sched_getaffinity(0))}
    if cpus:
        try:
            os.sched_setaffinity(0, cpus)
            granted["cpus"] = sorted(cpus)
        except OSError as exc:
            granted["cpus_refused"] = str(exc)
            log.warning(
                "%s: CPU affinity %s refused by the OS (%s); running on %s", part, list(cpus), exc, granted["cpus"]
            )
    if rt_priority is not None:
        if not 1 <= rt_priority <= 99:
            raise ConfigError(f"--rt-priority must be a SCHED_FIFO priority 1..99, got {rt_priority}")
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt_priority))
            granted["rt_priority"] = rt_priority
            granted["policy"] = "fifo"
        except (OSError, AttributeError) as exc:
            granted["rt_refused"] = str(exc)
            log.warning(
                "%s: SCHED_FIFO priority %d refused by the OS (%s); running at normal priority (agents "
                "SCHED_BATCH, the plant a fine timer). "
                "It needs root or CAP_SYS_NICE (and an RT budget: /proc/sys/kernel/sched_rt_runtime_us)",
                part,
                rt_priority,
                exc,
            )
    if granted["rt_priority"] is None:
        granted.update(_normal_priority_settings(part))
    return granted
