"""The loops that drive an AgentPart: lockstep (the plant's steps are the clock) and real time.

A driver owns waiting and the clock; the part only files messages and computes.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

from dicontrol.runtime.hop_trace import HopTrace
from dicontrol.runtime.lifecycle import Watchdog, wait_for_tokens
from dicontrol.runtime.loop_stats import LoopStats
from joint_agent.agent_part import AgentPart
from joint_agent.lockstep_step import AgentLockstepStep

log = logging.getLogger("dic.agent")

PEER_WAIT_S = 2.0  # after this, a lockstep step proceeds without a missing peer sample (held values)
NOTE_EVERY_S = 5.0


def wait_for_peers(agent: AgentPart, timeout_s: float) -> None:
    """Before the first step, wait until every peer has subscribed (its liveliness token is up).

    Otherwise a peer could publish its step-0 angle before we listen, and the
    run would not be reproducible. A restarted agent finds its peers at once.
    """
    wait_for_tokens(
        agent.bus,
        agent.keys,
        [f"agent{j}" for j in range(agent.n)],
        timeout_s,
        agent.name,
        "are `dic agent --joint I` running for every joint?",
    )


class _IdleNote:
    """Says so when no sensing has come for a while (from a watchdog thread: the driver blocks)."""

    def __init__(self, agent: AgentPart) -> None:
        self.agent = agent
        self.last = time.monotonic()

    def seen(self) -> None:
        self.last = time.monotonic()

    def check(self) -> None:
        if time.monotonic() - self.last > NOTE_EVERY_S:
            log.info(
                "agent %d: no sensing on %s for %.0f s: is `dic plant` running?",
                self.agent.joint,
                self.agent.sense_key,
                NOTE_EVERY_S,
            )
            self.last = time.monotonic()


def run_lockstep(agent: AgentPart, trace: HopTrace | None = None) -> None:
    """Answer every plant step once its needs are met (or PEER_WAIT_S has passed for a peer sample).

    ``trace`` marks each hop of a step (dicontrol/runtime/hop_trace.py); off by default.
    """
    bus = agent.bus
    mark = (trace or HopTrace(agent.name, None)).mark
    note = _IdleNote(agent)
    watchdog = Watchdog(1.0, note.check)
    stats = LoopStats()
    try:
        while True:
            bus.wait_hot()
            note.seen()
            k = agent.tick()
            if k is None or k <= agent.last_tick:
                if k is not None and k == agent.last_tick:
                    agent.resend()  # the plant resent this step: our command was lost or late
                continue
            start = time.perf_counter()
            mark("sense_in", k)
            step = AgentLockstepStep(agent, k)
            deadline = time.monotonic() + PEER_WAIT_S
            while unmet := step.unmet():
                bus.wait(0.5)
                step.received()
                if time.monotonic() > deadline:
                    if not agent.core.has_gains(k):  # without any row nothing can be computed: wait on
                        log.warning(
                            "agent %d: still waiting at step %d for %s on %s: is `dic orchestrator` running?",
                            agent.joint,
                            k,
                            unmet[0].describe(),
                            agent.keys.gains(agent.joint),
                        )
                        deadline = time.monotonic() + NOTE_EVERY_S
                    else:  # a late row or peer sample (a restarted orchestrator, a lost message): go on held
                        log.warning(
                            "agent %d: step %d proceeds without %s (held values used; the run is "
                            "no longer reproducible)",
                            agent.joint,
                            k,
                            ", ".join(n.describe() for n in unmet),
                        )
                        break
            step.finish()
            mark("cmd_out", k)
            stats.record(start, time.perf_counter() - start)
            agent.extra_stats["loop"] = stats
    finally:
        watchdog.stop()
        agent.extra_stats["loop"] = stats.snapshot()


PEER_WAIT_SHARE = 0.5  # drive mode in real time: of the drive lead, how long to wait for the peers' angles


def run_realtime(agent: AgentPart, trace: HopTrace | None = None) -> None:
    """Compute on each sensing as it comes, the newest only; the decoupler on whatever peer data is held.

    With the PD in the drives (one sensing a decoupler period) the angle goes out first, then the
    peers' angles of the same step are waited for up to PEER_WAIT_SHARE of the drive lead (they were
    sensed at the same moment), whatever is held is used after that, and the drive command follows.
    ``trace`` marks when the driver woke and when the command went out (dicontrol/runtime/hop_trace.py).
    """
    bus = agent.bus
    mark = (trace or HopTrace(agent.name, None)).mark
    note = _IdleNote(agent)
    watchdog = Watchdog(1.0, note.check)
    stats = LoopStats(period_s=agent.cfg.dt * agent.cfg.command_period_steps)
    compute = _drive_step if agent.drive_mode else _agent_step
    try:
        while True:
            bus.wait_hot()
            woke = time.monotonic_ns()
            start = time.perf_counter()
            note.seen()
            bus.poll()  # anything else already here: only the newest sensing is used
            bus.advance_to_time(time.monotonic())
            k = compute(agent, mark, woke)
            if k is not None:
                mark("cmd_out", k)
                stats.record(start, time.perf_counter() - start)
                agent.extra_stats["loop"] = stats
    finally:
        watchdog.stop()
        agent.extra_stats["loop"] = stats.snapshot()


def _agent_step(agent: AgentPart, mark: Callable[..., None], woke: int) -> int | None:
    """The command of the newest sensing, if it is new; its step, or None."""
    if not agent.step_realtime():
        return None
    k = agent.last_cmd.k if agent.last_cmd is not None else -1
    mark("sense_in", k, woke)
    return k


def _drive_step(agent: AgentPart, mark: Callable[..., None], woke: int) -> int | None:
    """Drive mode: for a new sensing, the angle out, the peers' of its step awaited a while, the drive command."""
    sense, last = agent.newest_sense, agent.core.last_sense
    if sense is None or (last is not None and sense.k <= last.k) or not agent.core.has_gains(sense.k + agent.lead):
        return None
    k = sense.k
    mark("sense_in", k, woke)
    agent.sensed(k)
    deadline = time.monotonic() + agent.cfg.dt * agent.lead * PEER_WAIT_SHARE
    while agent.unmet(k) and (left := deadline - time.monotonic()) > 0:
        agent.bus.wait(left)
        agent.bus.advance_to_time(time.monotonic())
    agent.send_drive(k, sense)
    return k
