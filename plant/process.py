"""The plant process: ArmSimulation behind Zenoh, stepped in lockstep with the agents.

Step k: publish each joint's sensing on that joint's key (and, every
state period, the ground truth on plant/state and plant/ee), wait until every
agent's command for step k has arrived, integrate one control period. A step
whose commands do not all arrive within RESEND_S is sensed again (by a
watchdog thread, since the main thread blocks in Zenoh's recv), so a message
lost at start-up or a restarted agent never stalls the arm for good.
"""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import zenoh

from dic_common.bus import BusOptions, Inbox, Rejections, open_session, serve_stats
from dic_common.config import SystemConfig
from dic_common.keys import Keys
from dic_common.lifecycle import Shutdown, Watchdog, fetch_config, install_signal_handlers
from dic_common.wire import (
    Sense,
    decode_command,
    decode_wrench,
    encode_ee,
    encode_map,
    encode_sense,
    encode_state,
)
from plant.simulation import ArmSimulation

log = logging.getLogger("dic.plant")

RESEND_S = 0.25
NOTE_EVERY_S = 5.0


class PlantProcess:
    def __init__(self, session: zenoh.Session, cfg: SystemConfig, record: Path | None = None) -> None:
        self.session, self.cfg = session, cfg
        self.keys = Keys(cfg.arm)
        self.sim = ArmSimulation(cfg)
        self.n = self.sim.n
        self.u_bound = 10.0 * self.sim.torque_limits  # commands beyond are nonsense, not saturation
        self.rejections = Rejections("plant")
        self.inbox = Inbox()
        self.cmd_index = {self.keys.cmd(i): i for i in range(self.n)}
        self.cmd_sub = session.declare_subscriber(self.keys.cmd("*"), zenoh.handlers.FifoChannel(4096))  # type: ignore[arg-type]
        self.subs: list[Any] = [self.cmd_sub,
                     session.declare_subscriber(self.keys.plant_wrench, self.inbox.callback("wrench"))]
        opts: dict[str, Any] = dict(express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self.pub_sense = [session.declare_publisher(self.keys.sense(i), **opts) for i in range(self.n)]
        self.pub_state = session.declare_publisher(self.keys.plant_state, **opts)
        self.pub_ee = session.declare_publisher(self.keys.plant_ee, **opts)
        self.stats = serve_stats(session, self.keys.stats("plant"), self.snapshot)
        self.record = record
        self.trace: list[np.ndarray] = []
        self.step_wall_s: list[float] = []
        self.resends = 0
        self.wrench_applied = np.zeros(6)  # wrench that acted over the step just integrated
        self.resend_lock = threading.Lock()
        self.current_sense: list[bytes] = []
        self.sense_sent_at = time.monotonic()
        self.got = [False] * self.n
        self.next_wait_note = time.monotonic() + NOTE_EVERY_S

    def snapshot(self) -> dict[str, Any]:
        snap = self.rejections.snapshot()
        snap.update(k=self.sim.k, resends=self.resends, wrench=self.sim.wrench.tolist())
        return snap

    def close(self) -> None:
        self.stats.undeclare()
        for sub in self.subs:
            sub.undeclare()
        for pub in [*self.pub_sense, self.pub_state, self.pub_ee]:
            pub.undeclare()

    def _publish_sensing(self) -> None:
        sim = self.sim
        q, dq, tau = sim.sense()
        k, t = sim.k, sim.t
        payloads = [encode_sense(Sense(k, t, float(q[i]), float(dq[i]), float(tau[i]))) for i in range(self.n)]
        with self.resend_lock:
            self.current_sense = payloads
            self.sense_sent_at = time.monotonic()
        for pub, payload in zip(self.pub_sense, payloads, strict=False):
            pub.put(payload)
        if k % self.cfg.state_period_steps == 0:
            self.pub_state.put(encode_state(k, t, q.tolist(), dq.tolist(), self.wrench_applied.tolist()))
            pos, quat = sim.ee_pose()
            self.pub_ee.put(encode_ee(k, t, pos.tolist(), quat.tolist()))
        if self.record is not None:
            self.trace.append(np.concatenate([[k], q, dq, tau]))

    def _apply_wrenches(self) -> None:
        for _, payload in self.inbox.drain():
            try:
                w = decode_wrench(payload, self.cfg.max_force_n, self.cfg.max_torque_nm)
            except Exception as exc:  # WireError, or a decoder bug: either way never applied
                self.rejections.reject_error(self.keys.plant_wrench, exc)
                continue
            self.sim.set_wrench(np.array(w.force), np.array(w.torque))

    def _resend_if_stuck(self) -> None:
        """Watchdog: sense the current step again if its commands are overdue."""
        with self.resend_lock:
            payloads, sent = self.current_sense, self.sense_sent_at
            if not payloads or time.monotonic() - sent < RESEND_S:
                return
            self.sense_sent_at = time.monotonic()
        self.resends += 1
        missing = [i for i in range(self.n) if not self.got[i]]
        if time.monotonic() > self.next_wait_note:
            log.info("plant: step %d waits for agents %s on %s: are `dic agent --joint I` running?",
                     self.sim.k, missing, self.keys.cmd(missing[0] if missing else 0))
            self.next_wait_note = time.monotonic() + NOTE_EVERY_S
        for i in missing:
            self.pub_sense[i].put(payloads[i])

    def _handle(self, key: str, payload: bytes, u: np.ndarray, got: list[bool]) -> None:
        i = self.cmd_index.get(key)
        if i is None:
            self.rejections.reject(key, "not a command key of this arm")
            return
        try:
            cmd = decode_command(payload, float(self.u_bound[i]))
        except Exception as exc:  # WireError, or a decoder bug: either way never applied
            self.rejections.reject_error(self.keys.cmd(i), exc)
            return
        if cmd.k == self.sim.k:
            u[i] = cmd.u
            got[i] = True
        # Commands for other steps are duplicates from a resend: harmless, ignored.

    def run(self) -> dict[str, Any]:
        """Step until the configured duration (or forever); return the run's statistics."""
        watchdog = Watchdog(RESEND_S / 2, self._resend_if_stuck)
        try:
            return self._loop()
        finally:
            watchdog.stop()

    def _loop(self) -> dict[str, Any]:
        total = self.cfg.total_steps
        u = np.zeros(self.n)
        t_prev = time.perf_counter()
        wall_start: float | None = None
        recv = self.cmd_sub.recv
        while total is None or self.sim.k < total:
            got = self.got = [False] * self.n
            self._apply_wrenches()
            self._publish_sensing()
            while not all(got):
                sample = recv()
                self._handle(str(sample.key_expr), sample.payload.to_bytes(), u, got)
            if wall_start is None:
                wall_start = time.perf_counter()  # timing starts once every agent answered
            self.wrench_applied = self.sim.wrench.copy()
            self.sim.step(u)
            now = time.perf_counter()
            self.step_wall_s.append(now - t_prev)
            t_prev = now
        self._publish_sensing()  # the final state, so observers see step `total`
        wall = time.perf_counter() - (wall_start or time.perf_counter())
        steps = np.array(self.step_wall_s[1:]) if len(self.step_wall_s) > 1 else np.array([0.0])
        return {
            "state": "finished", "k": self.sim.k, "t": self.sim.t, "steps": self.sim.k,
            "wall_s": wall, "steps_per_s": (self.sim.k - 1) / wall if wall > 0 else None,
            "step_p50_us": float(np.percentile(steps, 50) * 1e6),
            "step_p99_us": float(np.percentile(steps, 99) * 1e6),
            "resends": self.resends, "rejected": dict(self.rejections.counts),
        }

    def save_record(self) -> None:
        if self.record is not None and self.trace:
            np.save(self.record, np.array(self.trace))


def main(bus: BusOptions, arm: str, record: Path | None = None, config_timeout_s: float = 60.0) -> int:
    """Run the plant until its duration ends or SIGINT/SIGTERM. Returns the exit code."""
    install_signal_handlers()
    session = open_session(bus)
    plant: PlantProcess | None = None
    keys = Keys(arm)
    status_pub = session.declare_publisher(keys.plant_status)
    try:
        cfg = fetch_config(session, keys, config_timeout_s, "plant")
        plant = PlantProcess(session, cfg, record)
        log.info("plant up: robot %s, %g Hz control, %g Hz physics, duration %s", cfg.robot, cfg.rate_hz,
                 cfg.physics_rate_hz, "unlimited" if cfg.duration_s is None else f"{cfg.duration_s} s")
        result = plant.run()
        log.info("plant finished: %d steps in %.2f s wall, %.0f steps/s, p50 %.0f us, p99 %.0f us",
                 result["steps"], result["wall_s"], result["steps_per_s"] or 0, result["step_p50_us"],
                 result["step_p99_us"])
        status_pub.put(encode_map(result))
        time.sleep(0.2)  # let the status reach subscribers before the session closes
    except Shutdown:
        pass
    finally:
        if plant is not None:
            plant.save_record()
            plant.close()
        status_pub.undeclare()
        session.close()
    return 0
