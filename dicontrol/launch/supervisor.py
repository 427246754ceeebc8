"""`dic up`'s watch over a launched system: a part that dies is reported and, when asked, started again."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Any

from dicontrol.common.exit_codes import REFUSED
from dicontrol.launch.launcher import describe_exit
from dicontrol.runtime.lifecycle import Shutdown

log = logging.getLogger("dic.up")

RESTARTABLE = ("agent", "orchestrator", "plant", "router")  # part name prefixes `dic up --restart` starts again
MAX_RESTARTS = 5  # per part and run: a part that keeps dying is a fault to look at, not to hide
POLL_S = 0.2  # how often the parts' exits are looked at [s]


@dataclass
class Supervision:
    """How a supervised run went: restarts per part, every death (part, how, monotonic time [s]), and
    whether a stop signal (Shutdown) ended it."""

    restarts: dict[str, int] = field(default_factory=dict)
    deaths: list[dict[str, Any]] = field(default_factory=list)
    interrupted: bool = False


def supervise(system: Any, restart: bool) -> Supervision:
    """Watch ``system`` (a launched System) until its plant ends with success, a part dies that may not be
    started again (``restart`` False, a part not in RESTARTABLE, or past MAX_RESTARTS), or a stop signal."""
    out = Supervision()
    try:
        while True:
            time.sleep(POLL_S)
            exited = system.exited()
            if not exited:
                continue
            if exited.get("plant") == 0:
                return out  # the duration is reached
            for name, code in sorted(exited.items()):
                out.deaths.append({"part": name, "how": describe_exit(code), "wall_s": round(time.monotonic(), 3)})
                log.error("up: %s died (%s)", name, describe_exit(code))
            if not restart or not all(  # a part that refused to start (exit 2) would only refuse again
                n.startswith(RESTARTABLE) and out.restarts.get(n, 0) < MAX_RESTARTS and c != REFUSED
                for n, c in exited.items()
            ):
                return out
            for name in sorted(exited):
                out.restarts[name] = out.restarts.get(name, 0) + 1
                system.restart(name)
                log.warning("up: %s started again (restart %d of at most %d)", name, out.restarts[name], MAX_RESTARTS)
    except Shutdown:
        out.interrupted = True
        return out
