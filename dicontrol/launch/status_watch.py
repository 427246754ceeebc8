"""What `dic status` shows: every part on the bus, from any host: alive, step, rate, late commands, rejections.

``snapshot`` reads it once; ``status_frames`` reads it again every interval and yields each table as text (the
command prints them).
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

from dicontrol.config.command_defaults import STATUS_INTERVAL_S
from dicontrol.launch.client import SystemClient
from dicontrol.protocol.part_stats import AgentStats, OrchestratorStats, PartStats, PlantStats, stats_to_map


def _step(s: PartStats) -> int | None:
    """What the status calls a part's step: the plant's newest, the commands an agent computed; none otherwise."""
    if isinstance(s, PlantStats):
        return s.k
    return s.steps if isinstance(s, AgentStats) else None


def _row(part: str, alive: bool, s: PartStats | None, rate: float | None) -> list[str]:
    if s is None:
        return [part, "yes" if alive else "NO", "-", "-", "-", "-", "no reply"]
    step = _step(s)
    late = s.late_commands if isinstance(s, PlantStats) else None
    extra = []
    if isinstance(s, AgentStats):
        extra.append(f"held {s.held_commands}, stale peer steps {s.stale_peer_steps}")
        ages = [a for a in s.peer_age_ms.values() if a is not None]
        if ages:
            extra.append(f"peer data up to {max(ages):.0f} ms old")
        for role, n in s.second_senders.items():
            if n:
                extra.append(f"REFUSED {n} from a second {role}")
    if isinstance(s, OrchestratorStats):
        extra.append(f"rows v{s.version}")
        est = s.wrench_estimate
        if est is not None:
            f = ", ".join(f"{v:.2f}" for v in est.force)
            t = ", ".join(f"{v:.2f}" for v in est.torque)
            extra.append(f"wrench felt: force [{f}] N, torque [{t}] N m")
    return [
        part,
        "yes" if alive else "NO",
        "-" if step is None else str(step),
        "-" if rate is None else f"{rate:,.0f}",
        "-" if late is None else ",".join(map(str, late)),
        str(sum(s.rejected.values())),
        "; ".join(extra),
    ]


@dataclass(frozen=True)
class StatusSnapshot:
    """Which parts hold their liveliness token, and every part's statistics, once."""

    alive: tuple[str, ...]
    parts: Mapping[str, PartStats]

    def to_dict(self) -> dict[str, Any]:
        """What `dic status --json` prints: the parts' statistics as their wire maps."""
        return {"alive": list(self.alive), "parts": {p: stats_to_map(s) for p, s in self.parts.items()}}


def snapshot(client: SystemClient) -> StatusSnapshot:
    """Liveliness and statistics of every part, once."""
    alive = {k.split("/")[-1] for k in client.bus.alive(client.keys.alive("*"))}
    return StatusSnapshot(tuple(sorted(alive)), client.all_stats())


def status_frames(
    client: SystemClient, interval_s: float = STATUS_INTERVAL_S, count: int | None = None
) -> Iterator[tuple[StatusSnapshot, str]]:
    """Every ``interval_s`` [s] (``count`` times, or until the caller stops), the snapshot and its table: one row
    per part, with its step rate from the snapshot before."""
    previous: dict[str, tuple[float, int]] = {}
    shown = 0
    while count is None or shown < count:
        snap = snapshot(client)
        now = time.monotonic()
        names = sorted(set(snap.alive) | set(snap.parts))
        rows = [["part", "alive", "step", "steps/s", "late commands", "rejected", ""]]
        for name in names:
            s = snap.parts.get(name)
            step = None if s is None else _step(s)
            rate = None
            if step is not None and name in previous:
                t0, k0 = previous[name]
                rate = (step - k0) / (now - t0) if now > t0 else None
            if step is not None:
                previous[name] = (now, step)
            rows.append(_row(name, name in snap.alive, s, rate))
        widths = [max(len(r[c]) for r in rows) for c in range(len(rows[0]))]
        table = "\n".join("  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip() for r in rows)
        yield snap, f"dic status: arm {client.keys.arm}, {len(snap.alive)} alive\n{table}\n"
        shown += 1
        if count is None or shown < count:
            time.sleep(interval_s)
