"""The few lines a run ends with: steps, late commands, what the impaired links did, rejections."""

from __future__ import annotations

from typing import Any


def summarize(stats: dict[str, dict[str, Any]]) -> list[str]:
    """Readable lines from every part's final statistics (as ``dic up --stats-json`` writes them)."""
    lines = []
    plant = stats.get("plant")
    if plant is not None:
        lines.append(f"plant: {plant.get('steps')} steps, late commands per joint {plant.get('late_commands')}")
    for part in sorted(p for p in stats if p.startswith("agent")):
        s = stats[part]
        lines.append(f"{part}: {s.get('steps')} computed, {s.get('held_commands')} held, "
                     f"{s.get('stale_peer_steps')} stale peer steps")
    for part, s in sorted(stats.items()):
        for link, c in sorted((s.get("links") or {}).items()):
            lines.append(f"{part} link {link}: sent {c['sent']}, delivered {c['delivered']}, dropped {c['dropped']}, "
                         f"duplicated {c['duplicated']}, late {c['late']}")
        if s.get("rejected"):
            lines.append(f"{part} rejected {s['rejected']}")
    missing = {"plant", "orchestrator"} - set(stats)
    if missing and stats:
        lines.append(f"no final statistics from {sorted(missing)}")
    return lines
