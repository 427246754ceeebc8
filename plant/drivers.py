"""The loops that drive a PlantPart: lockstep (wait for every command) and real time (the wall clock).

Lockstep: publish sensing k, wait until every joint's command for k has gone
through its link, integrate. A step whose commands do not all arrive within
RESEND_S is sensed again (from a watchdog thread, since the driver blocks in
the transport), so a message lost at start-up or a restarted agent never
stalls the arm for good.

Real time: as hardware, the plant never waits. At each tick of the control
period it integrates the step just ended with each joint's newest command
(late ones counted), then publishes the next sensing. If the process itself
wakes late, the missed ticks are integrated with the commands held, counted
as deadline misses (the arm does not stop moving because its computer was slow).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import Any

import numpy as np

from dicontrol.common.errors import WireError
from dicontrol.protocol.part_stats import AgentStats, decode_stats
from dicontrol.protocol.wire import MAX_STEP
from dicontrol.runtime.hop_trace import HopTrace
from dicontrol.runtime.lifecycle import Watchdog, wait_for_tokens
from dicontrol.runtime.loop_stats import LoopStats
from plant.lockstep_step import plant_lockstep_step
from plant.plant_part import PlantPart

log = logging.getLogger("dic.plant")

RESEND_S = 0.25
NOTE_EVERY_S = 5.0
FIRST_COMMANDS_S = 5.0  # real time, drive mode: how long the clock waits for every joint's first drive command


class _Resender:
    """Watchdog: sense the current step again if its commands are overdue."""

    def __init__(self, plant: PlantPart) -> None:
        self.plant = plant
        self.lock = threading.Lock()
        self.sent_at = time.monotonic()
        self.payloads: list[bytes] = []
        self.k = 0  # the step sensed last
        self.wait_k = 0  # the step whose commands the plant waits for (the lead after k in drive mode)
        self.resends = 0
        self.next_note = time.monotonic() + NOTE_EVERY_S

    def sent(self, k: int, payloads: list[bytes]) -> None:
        with self.lock:
            self.k, self.payloads, self.sent_at = k, payloads, time.monotonic()

    def waiting(self, k: int) -> None:
        """The plant waits for the commands of step k now (the watchdog's clock starts here)."""
        with self.lock:
            self.wait_k, self.sent_at = k, time.monotonic()

    def check(self) -> None:
        with self.lock:
            if not self.payloads or time.monotonic() - self.sent_at < RESEND_S:
                return
            self.sent_at = time.monotonic()
            k, payloads, wait_k = self.k, self.payloads, self.wait_k
        missing = self.plant.commands_through(wait_k)
        if not missing:
            return
        self.resends += 1
        if time.monotonic() > self.next_note:
            log.info(
                "plant: step %d waits for agents %s on %s: are `dic agent --joint I` running?",
                k,
                missing,
                self.plant.keys.cmd(missing[0]),
            )
            self.next_note = time.monotonic() + NOTE_EVERY_S
        for i in missing:
            self.plant.pub_sense[i].put(payloads[i], stamp=k)


def wait_for_agents(plant: PlantPart, timeout_s: float) -> None:
    """Before step 0, wait until every agent is up with its rows (its liveliness token), then start anyway.

    A real-time plant never waits once it runs, so it must not start before the agents
    can answer; in lockstep this only spares the resends of step 0.
    """
    wait_for_tokens(
        plant.bus,
        plant.keys,
        [f"agent{i}" for i in range(plant.n)],
        timeout_s,
        "plant",
        "are `dic agent --joint I` running?",
    )


def resume_if_running(plant: PlantPart, timeout_s: float = 3.0) -> int | None:
    """A plant started while agents are running (its predecessor died) goes on where they are.

    Each agent is asked for its newest sensed step and angle, again until it answers, for up to
    ``timeout_s`` (a new session learns of the others' queryables a moment after it connects, while
    the agents reconnect to it; a liveliness query then can miss tokens that are there, so every
    agent is asked); the plant starts one step after the newest, at those angles (the start posture
    for a joint that does not answer), at rest, with every brake on until the commands flow
    (PlantPart.resume). Returns the step resumed at, or None on a fresh start (no agent has sensed
    anything yet). Call it once the agents are up (wait_for_agents).
    """
    newest: dict[int, tuple[int, float]] = {}
    asking = list(range(plant.n))
    deadline = time.monotonic() + timeout_s
    while asking and time.monotonic() < deadline:
        asking = [i for i in asking if not _ask_newest(plant, i, newest)]
        if asking:
            time.sleep(0.05)
    if asking:
        log.warning("plant: agents %s are up but did not say where they are within %.0f s", asking, timeout_s)
    if not newest:
        log.info("plant: a fresh start (no agent has sensed a step yet)")
        return None
    k = max(step for step, _ in newest.values()) + 1
    # drive mode: at the start of a command period (the agents sense there)
    k = -(-k // plant.command_period) * plant.command_period
    q = np.array(plant.cfg.start_posture, dtype=float)
    for i, (_, angle) in newest.items():
        q[i] = angle
    log.warning(
        "plant: agents %s are running (a plant before this one died): resuming at step %d from their angles %s",
        sorted(newest),
        k,
        np.round(q, 4).tolist(),
    )
    plant.resume(k, q)
    return k


def _ask_newest(plant: PlantPart, i: int, newest: dict[int, tuple[int, float]]) -> bool:
    """Ask agent i for its newest sensed step and angle; True once it has answered (whatever it said)."""
    replies = plant.bus.query(plant.keys.stats(f"agent{i}"), timeout_s=0.5)
    for reply in replies:
        try:
            stats = decode_stats(f"agent{i}", reply.payload)
            assert isinstance(stats, AgentStats)  # decode_stats("agent<i>", ...) gives nothing else
            k, q = stats.newest_step, stats.newest_q  # a whole number and a number, or None
            if k is not None and q is not None and 0 <= k < MAX_STEP and math.isfinite(q):
                newest[i] = (k, q)
            elif k is not None:
                plant.rejections.reject(
                    reply.key, f"agent {i}'s newest step {k!r} and angle {q!r} are not a step and a finite angle"
                )
        except WireError as exc:
            plant.rejections.reject_error(reply.key, exc)
    return bool(replies)


def _wait_first_commands(plant: PlantPart, timeout_s: float) -> None:
    """Real time, drive mode: before the wall clock starts, wait for every joint's first drive command.

    Each agent answers the first sensing with a command for that step (and the next period); once the
    clock runs the plant never waits, so an agent still starting would only make the first periods late.
    """
    k = plant.k
    deadline = time.monotonic() + timeout_s
    while (missing := plant.commands_through(k)) and time.monotonic() < deadline:
        if not plant.bus.poll():
            time.sleep(0.001)
    if missing:
        log.warning(
            "plant: no first drive command from joints %s within %.0f s; starting the clock anyway "
            "(their drives hold the joints with the brakes on)",
            missing,
            timeout_s,
        )


def run_lockstep(plant: PlantPart, trace: HopTrace | None = None) -> dict[str, Any]:
    """Step until the configured duration (or forever); return the run's statistics.

    ``trace`` marks each hop of a step (dicontrol/runtime/hop_trace.py); off by default.
    """
    bus = plant.bus
    mark = (trace or HopTrace("plant", None)).mark
    total = plant.cfg.total_steps
    resender = _Resender(plant)
    watchdog = Watchdog(RESEND_S / 2, resender.check)
    stats = LoopStats()
    plant.extra_stats.update(loop=stats, resends=0)  # inserted before any stats query can iterate them
    k0 = plant.first_step = plant.k
    wall_start: float | None = None

    def answered(k: int) -> None:
        resender.sent(k, plant.current_sense)

    def await_commands(k: int) -> None:
        resender.waiting(k)
        while plant.commands_through(k):
            bus.wait_hot()
            mark("cmd_wake", k)

    try:
        while total is None or plant.k < total:
            while plant.held_at(plant.k):  # an experiment's client decides what this step gets
                bus.wait(0.05)
            start = time.perf_counter()
            plant_lockstep_step(plant, answered=answered, received=bus.poll, await_commands=await_commands, mark=mark)
            if wall_start is None:
                wall_start = time.perf_counter()  # timing starts once every agent answered the first step
            stats.record(start, time.perf_counter() - start)
            plant.extra_stats["resends"] = resender.resends
    finally:
        watchdog.stop()
    plant.publish_sensing()  # the final state, so observers see step `total`
    return _summary(plant, stats, wall_start, k0)


def run_realtime(plant: PlantPart, trace: HopTrace | None = None) -> dict[str, Any]:
    """Step on the wall clock at the control rate until the duration (or forever).

    ``trace`` marks each tick's wake, integration and publishing (dicontrol/runtime/hop_trace.py); off by default.
    """
    bus = plant.bus
    mark = (trace or HopTrace("plant", None)).mark
    total = plant.cfg.total_steps
    period = plant.cfg.dt
    stats = LoopStats(period_s=period)
    plant.extra_stats.update(loop=stats, mode="realtime")
    plant.hold_until_commanded()
    mark("sense_start", plant.k)
    plant.publish_sensing()
    mark("sense_end", plant.k)
    if plant.drive_mode:
        _wait_first_commands(plant, FIRST_COMMANDS_S)
    t0 = time.monotonic()
    k0 = plant.first_step = plant.k  # 0, or the step a plant started again resumes at
    wall_start = time.perf_counter()
    while total is None or plant.k < total:
        tick = t0 + (plant.k - k0 + 1) * period
        delay = tick - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        start = time.perf_counter()
        now = time.monotonic()
        mark("cmds_in", plant.k)
        bus.poll()  # first what has come, then release what is due (a message may be due on arrival)
        bus.advance_to_time(now)
        behind = int((now - tick) / period)  # whole periods the process woke late
        if total is not None:
            behind = min(behind, total - plant.k - 1)
        for _ in range(min(behind, 1000)):
            plant.integrate()  # missed ticks: the arm keeps moving on held commands
            with stats.lock:
                stats.deadline_misses += 1
            if plant.drive_mode and plant.senses_at(plant.k):
                plant.publish_sensing()  # the agents' one sensing a period is not skipped
        plant.integrate()
        mark("step_end", plant.k - 1)
        mark("sense_start", plant.k)
        plant.publish_sensing(to_agents=plant.senses_at(plant.k))
        mark("sense_end", plant.k)
        stats.record(start, time.perf_counter() - start)
    return _summary(plant, stats, wall_start, k0)


def _summary(plant: PlantPart, stats: LoopStats, wall_start: float | None, k0: int = 0) -> dict[str, Any]:
    wall = time.perf_counter() - (wall_start or time.perf_counter())
    periods = np.array(stats.periods) if stats.periods else np.array([0.0])
    snap = plant.snapshot()
    snap.update(
        state="finished",
        t=plant.sim.t,
        wall_s=wall,
        steps_per_s=(plant.k - k0 - 1) / wall if wall > 0 else None,
        step_p50_us=float(np.percentile(periods, 50) * 1e6),
        step_p99_us=float(np.percentile(periods, 99) * 1e6),
    )
    return snap
