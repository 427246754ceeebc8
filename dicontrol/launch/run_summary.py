"""The few lines a run ends with: steps, late commands, faults and brakes, what the impaired links did, rejections."""

from __future__ import annotations

from typing import Any


def late_share(plant: dict[str, Any]) -> float | None:
    """The share of command periods integrated with a held command, over every joint, from the plant's statistics.

    A command period is a control step with ``--pd-loop agent`` and a decoupler period with ``drive``;
    None when the statistics do not say.
    """
    late, periods = plant.get("late_commands"), plant.get("command_periods")
    if not late or not periods:
        return None
    return sum(late) / max(1, sum(periods))


def summarize(stats: dict[str, dict[str, Any]]) -> list[str]:
    """Readable lines from every part's final statistics (as ``dic up --stats-json`` writes them)."""
    lines = []
    plant = stats.get("plant")
    if plant is not None:
        share = late_share(plant)
        lines.append(
            f"plant: {plant.get('steps')} steps, late commands per joint {plant.get('late_commands')} of "
            f"{(plant.get('command_periods') or ['?'])[0]} command periods each"
            + ("" if share is None else f" ({100 * share:.3g} %)")
        )
        brakes = [e for e in plant.get("events") or [] if e.get("event") in ("brake", "release")]
        if brakes or plant.get("braked_steps"):
            told = ", ".join(
                f"{e['event']} at step {e.get('step')}"
                + (f" ({e['reason']}, joints {e['joints']})" if e["event"] == "brake" else "")
                for e in brakes
            )
            lines.append(
                f"plant: braked for {plant.get('braked_steps')} steps: {told}"
                + ("; STILL BRAKED at the end" if plant.get("lost_brake") or plant.get("safe_stop") else "")
            )
        if plant.get("resumed_at") is not None:
            lines.append(f"plant: started again, resumed at step {plant['resumed_at']}")
    for part in sorted(p for p in stats if p.startswith("agent")):
        s = stats[part]
        dropped = {j: c for j, c in (s.get("dropped_peer_steps") or {}).items() if c}
        lines.append(
            f"{part}: {s.get('steps')} computed, {s.get('held_commands')} held, "
            f"{s.get('stale_peer_steps')} stale peer steps"
            + (f", decoupler terms dropped for {dropped} steps (peer: steps)" if dropped else "")
        )
    for part, s in sorted(stats.items()):
        for link, c in sorted((s.get("links") or {}).items()):
            lines.append(
                f"{part} link {link}: sent {c['sent']}, delivered {c['delivered']}, dropped {c['dropped']}, "
                f"duplicated {c['duplicated']}, late {c['late']}"
            )
        if s.get("rejected"):
            lines.append(f"{part} rejected {s['rejected']}")
    missing = {"plant", "orchestrator"} - set(stats)
    if missing and stats:
        lines.append(f"no final statistics from {sorted(missing)}")
    return lines
