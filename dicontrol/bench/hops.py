"""Where a lockstep step's time goes: the hop traces of a run (dicontrol/runtime/hop_trace.py) turned into a breakdown.

All times are medians over the traced steps, in microseconds, on the
system-wide monotonic clock. For agent i, ``wake`` runs from the plant starting
to publish step k to agent i's driver holding its sensing, and ``compute`` from
then to its command put; ``return`` runs from the last command put to the
plant holding every command.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from dicontrol.runtime.hop_trace import CODE


def _by_step(rows: np.ndarray, event: str, first: bool = True) -> dict[int, int]:
    """Step -> time [ns] of ``event`` (the first, or the last, mark of it in that step)."""
    sel = rows[rows[:, 0] == CODE[event]]
    out: dict[int, int] = {}
    for _, k, t in sel:
        if first and int(k) in out:
            continue
        out[int(k)] = int(t)
    return out


def load(folder: Path, joints: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """The plant's and each agent's event rows, shape (events, 3): code, step, ns."""
    missing = [p for p in ["plant", *[f"agent{i}" for i in range(joints)]] if not (folder / f"{p}.npy").exists()]
    if missing:
        raise FileNotFoundError(f"no hop trace from {', '.join(missing)} in {folder}")
    return np.load(folder / "plant.npy"), [np.load(folder / f"agent{i}.npy") for i in range(joints)]


def breakdown(plant: np.ndarray, agents: list[np.ndarray], skip: int = 200) -> dict[str, Any]:
    """Median time of each hop of a step [µs], and the command wake-ups of the plant per step.

    Args:
        plant: The plant's rows (code, step, ns), shape (events, 3).
        agents: Each agent's rows, same layout.
        skip: Steps left out at the start (connections warming up).
    """
    start, end = _by_step(plant, "sense_start"), _by_step(plant, "sense_end")
    cmds, done = _by_step(plant, "cmds_in"), _by_step(plant, "step_end")
    sense_in = [_by_step(a, "sense_in") for a in agents]
    cmd_out = [_by_step(a, "cmd_out") for a in agents]
    steps = sorted(
        k
        for k in start
        if k >= skip
        and k + 1 in start
        and k in done
        and k in cmds
        and all(k in s and k in c for s, c in zip(sense_in, cmd_out, strict=True))
    )
    if not steps:
        raise ValueError("no complete step in the hop traces (too short a run?)")
    wake_codes = plant[plant[:, 0] == CODE["cmd_wake"]][:, 1]
    wakes = np.bincount(wake_codes[wake_codes >= 0].astype(np.int64))

    def med(values: list[float]) -> float:
        return float(np.median(values) / 1e3)

    per_agent = [
        {
            "wake_us": med([s[k] - start[k] for k in steps]),
            "compute_us": med([c[k] - s[k] for k in steps]),
        }
        for s, c in zip(sense_in, cmd_out, strict=True)
    ]
    last_out = {k: max(c[k] for c in cmd_out) for k in steps}
    return {
        "steps": len(steps),
        "step_us": med([start[k + 1] - start[k] for k in steps]),
        "publish_us": med([end[k] - start[k] for k in steps]),
        "first_agent_wake_us": med([min(s[k] for s in sense_in) - start[k] for k in steps]),
        "last_command_out_us": med([last_out[k] - start[k] for k in steps]),
        "return_us": med([cmds[k] - last_out[k] for k in steps]),
        "integrate_us": med([done[k] - cmds[k] for k in steps]),
        "bookkeeping_us": med([start[k + 1] - done[k] for k in steps]),
        "plant_wakes_per_step": float(np.median(wakes[steps])),
        "agents": per_agent,
    }


def table(b: dict[str, Any]) -> str:
    """The breakdown as the text table `dic bench --hops` prints."""
    lines = [
        f"one step, median of {b['steps']} steps: {b['step_us']:.0f} us",
        f"  plant publishes {len(b['agents'])} sensing messages   {b['publish_us']:7.0f} us",
        f"  first agent woken after          {b['first_agent_wake_us']:7.0f} us",
        f"  last command put at              {b['last_command_out_us']:7.0f} us",
        f"  plant holds every command after  {b['return_us']:7.0f} us more ({b['plant_wakes_per_step']:.0f} wake-ups)",
        f"  integrate                        {b['integrate_us']:7.0f} us",
        f"  bookkeeping to the next step     {b['bookkeeping_us']:7.0f} us",
        "  agent  woken at  computes for",
    ]
    lines += [f"  {i:5d} {a['wake_us']:8.0f} us {a['compute_us']:9.0f} us" for i, a in enumerate(b["agents"])]
    return "\n".join(lines)


def realtime_breakdown(plant: np.ndarray, agents: list[np.ndarray], skip: int = 200) -> dict[str, Any]:
    """Where a real-time step's budget goes, per agent [µs, p50/p99 over the traced steps].

    Step k's budget runs from the plant starting to publish its sensing to the next tick, when the
    plant takes each joint's newest command and integrates step k; a command put after that tick is
    late. ``wake``: publish start to the agent's driver waking for it; ``compute``: waking to its
    command put; ``round``: publish start to the put. A step the agent never computed on (it took a
    newer sensing first) counts as late, as ``skipped``. For the late steps, the median wake and
    compute say which hop made them late. Steps the plant integrated in a catch-up after waking a whole
    period late have no tick mark and are left out (the plant's own late-command count has them).
    """
    start, tick = _by_step(plant, "sense_start"), _by_step(plant, "cmds_in")
    publish = _by_step(plant, "sense_end")
    steps = sorted(k for k in start if k >= skip and k in tick and k in publish)
    if not steps:
        raise ValueError("no complete real-time step in the hop traces (too short a run?)")

    def pct(values: list[float]) -> dict[str, float | None]:
        if not values:
            return {"p50": None, "p99": None}
        a = np.array(values) / 1e3
        return {"p50": float(np.percentile(a, 50)), "p99": float(np.percentile(a, 99))}

    per_agent = []
    for rows in agents:
        sense_in, cmd_out = _by_step(rows, "sense_in"), _by_step(rows, "cmd_out")
        done = [k for k in steps if k in cmd_out and k in sense_in]
        late = [k for k in done if cmd_out[k] > tick[k]]
        per_agent.append(
            {
                "wake_us": pct([sense_in[k] - start[k] for k in done]),
                "compute_us": pct([cmd_out[k] - sense_in[k] for k in done]),
                "round_us": pct([cmd_out[k] - start[k] for k in done]),
                "late": len(late),
                "skipped": len(steps) - len(done),
                "late_wake_us": pct([sense_in[k] - start[k] for k in late])["p50"],
                "late_compute_us": pct([cmd_out[k] - sense_in[k] for k in late])["p50"],
            }
        )
    return {
        "steps": len(steps),
        "budget_us": pct([tick[k] - start[k] for k in steps]),
        "publish_us": pct([publish[k] - start[k] for k in steps]),
        "agents": per_agent,
    }


def realtime_table(b: dict[str, Any]) -> str:
    """The real-time breakdown as the text table `dic bench --mode realtime --hops` prints."""

    def f(d: dict[str, float | None]) -> str:
        return " / ".join("   -" if v is None else f"{v:5.0f}" for v in (d["p50"], d["p99"]))

    def g(v: float | None) -> str:
        return "    -" if v is None else f"{v:5.0f}"

    n = b["steps"]
    lines = [
        f"real-time steps traced: {n}; [us] as p50 / p99",
        f"  budget (publish start to the next tick)  {f(b['budget_us'])}",
        f"  plant publishes {len(b['agents'])} sensing messages     {f(b['publish_us'])}",
        "  agent  woken at       computes       put at         late  skipped   late steps: woken, computes",
    ]
    lines += [
        f"  {i:5d}  {f(a['wake_us'])}  {f(a['compute_us'])}  {f(a['round_us'])}  "
        f"{100 * a['late'] / n:5.2f} %  {100 * a['skipped'] / n:5.2f} %   {g(a['late_wake_us'])}  "
        f"{g(a['late_compute_us'])}"
        for i, a in enumerate(b["agents"])
    ]
    return "\n".join(lines)
