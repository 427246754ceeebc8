"""The few lines a run ends with: steps, late commands, faults and brakes, what the impaired links did, rejections."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from dicontrol.common.errors import WireError
from dicontrol.protocol.part_stats import (
    AgentStats,
    BrakeEvent,
    PartStats,
    PlantStats,
    ReleaseEvent,
    stats_from_map,
    stats_type,
)


def summarize(stats: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Readable lines from every part's final statistics, by part, as their wire maps (as ``dic up --stats-json``
    writes them; ``up`` holds the launcher's own restarts and deaths). A part's map that is malformed gets a
    line saying why instead."""
    lines = []
    typed: dict[str, PartStats] = {}
    for part, data in stats.items():
        if stats_type(part) is None:
            continue
        try:
            typed[part] = stats_from_map(part, data)
        except WireError as exc:
            lines.append(f"{part}: its final statistics are malformed ({exc})")
    plant = typed.get("plant")
    if isinstance(plant, PlantStats):
        share = plant.late_share
        lines.append(
            f"plant: {plant.steps} steps, late commands per joint {list(plant.late_commands)} of "
            f"{(plant.command_periods or ['?'])[0]} command periods each"
            + ("" if share is None else f" ({100 * share:.3g} %)")
        )
        brakes = [e for e in plant.events if isinstance(e, BrakeEvent | ReleaseEvent)]
        if brakes or plant.braked_steps:
            told = ", ".join(
                f"{e.event} at step {e.step}"
                + (f" ({e.reason}, joints {list(e.joints)})" if isinstance(e, BrakeEvent) else "")
                for e in brakes
            )
            lines.append(
                f"plant: braked for {plant.braked_steps} steps: {told}"
                + ("; STILL BRAKED at the end" if plant.braked_at_end else "")
            )
        if plant.resumed_at is not None:
            lines.append(f"plant: started again, resumed at step {plant.resumed_at}")
    for part in sorted(p for p in typed if p.startswith("agent")):
        s = typed[part]
        assert isinstance(s, AgentStats)
        dropped = {j: c for j, c in s.dropped_peer_steps.items() if c}
        lines.append(
            f"{part}: {s.steps} computed, {s.held_commands} held, {s.stale_peer_steps} stale peer steps"
            + (f", decoupler terms dropped for {dropped} steps (peer: steps)" if dropped else "")
        )
    for part, s in sorted(typed.items()):
        links = s.links
        for link, c in sorted(links.items()):
            lines.append(
                f"{part} link {link}: sent {c.sent}, delivered {c.delivered}, dropped {c.dropped}, "
                f"duplicated {c.duplicated}, late {c.late}"
            )
        if s.rejected:
            lines.append(f"{part} rejected {dict(s.rejected)}")
    missing = {"plant", "orchestrator"} - set(stats)
    if missing and stats:
        lines.append(f"no final statistics from {sorted(missing)}")
    return lines
