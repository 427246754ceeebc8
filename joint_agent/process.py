"""The joint agent process: its AgentCore behind Zenoh.

It reads only its own joint's sensing from the plant, its peers' angles from
the peers, and its gain row from the orchestrator; it publishes its command
every step and its angle at the decoupler rate.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import zenoh

from dic_common.arm_model import ArmModel
from dic_common.bus import BusOptions, Inbox, Rejections, open_session, query_all, serve_stats
from dic_common.config import SystemConfig
from dic_common.errors import ConfigError
from dic_common.keys import Keys
from dic_common.lifecycle import Shutdown, Watchdog, fetch_config, install_signal_handlers
from dic_common.robots import get_robot, torque_limits
from dic_common.wire import (
    Command,
    Sense,
    decode_angle,
    decode_gains,
    decode_sense,
    encode_angle,
    encode_command,
)
from joint_agent.agent_core import AgentCore
from joint_agent.gravity import make_gravity

log = logging.getLogger("dic.agent")

PEER_WAIT_S = 2.0  # after this, a missing peer sample is replaced by the held value
NOTE_EVERY_S = 5.0


class AgentProcess:
    """Main loop of agent ``joint``: take inbox items in order, answer each sense."""

    def __init__(self, session: zenoh.Session, cfg: SystemConfig, joint: int) -> None:
        spec = get_robot(cfg.robot)
        if not 0 <= joint < spec.joints:
            raise ConfigError(f"joint {joint} does not exist on {cfg.robot}; valid: 0..{spec.joints - 1}")
        self.session, self.cfg, self.joint = session, cfg, joint
        self.keys = Keys(cfg.arm)
        self.n = spec.joints
        u_max = torque_limits(spec)[joint]
        self.core = AgentCore(cfg, joint, make_gravity(ArmModel(spec), joint), u_max)
        self.rejections = Rejections(f"agent{joint}")
        self.inbox = Inbox()
        self.last_cmd: Command | None = None
        self.last_sense_at = time.monotonic()
        self.steps = 0
        self.sense_sub = session.declare_subscriber(self.keys.sense(joint), zenoh.handlers.FifoChannel(1024))
        self.subs: list[Any] = [
            self.sense_sub,
            session.declare_subscriber(self.keys.gains(joint), self.inbox.callback("gains")),
        ]
        for j in range(self.n):
            if j != joint:
                self.subs.append(session.declare_subscriber(self.keys.angle(j), self.inbox.callback(f"angle:{j}")))
        self.pub_cmd = session.declare_publisher(self.keys.cmd(joint), express=True,
                                                 congestion_control=zenoh.CongestionControl.BLOCK)
        self.pub_angle = session.declare_publisher(self.keys.angle(joint), express=True,
                                                   congestion_control=zenoh.CongestionControl.BLOCK)
        self.stats = serve_stats(session, self.keys.stats(f"agent{joint}"), self.snapshot)
        # Declared after every subscription: a peer seeing it knows our subscriptions exist.
        self.token = session.liveliness().declare_token(self.keys.alive(f"agent{joint}"))

    def snapshot(self) -> dict[str, Any]:
        snap = self.rejections.snapshot()
        snap.update(steps=self.steps, stale_peer_steps=self.core.stale_peer_steps,
                    gains_version=None if self.core.row is None else self.core.row.version,
                    decoupler=None if self.core.row is None else self.core.row.decoupler)
        return snap

    def close(self) -> None:
        self.token.undeclare()
        self.stats.undeclare()
        for sub in self.subs:
            sub.undeclare()
        self.pub_cmd.undeclare()
        self.pub_angle.undeclare()

    # --- message handling ------------------------------------------------------------

    def _file(self, tag: str, payload: bytes) -> Sense | None:
        """Decode and file one inbox item; return it if it is a sense message."""
        try:
            if tag == "sense":
                return decode_sense(payload)
            if tag == "gains":
                self.core.offer_row(decode_gains(payload, self.n, self.joint))
            else:
                peer = int(tag.split(":")[1])
                current = None if self.last_cmd is None else self.last_cmd.k
                self.core.offer_angle(peer, decode_angle(payload), current)
        except Exception as exc:  # WireError, or a decoder bug: either way never applied
            key = self.keys.sense(self.joint) if tag == "sense" else (
                self.keys.gains(self.joint) if tag == "gains" else self.keys.angle(int(tag.split(":")[1])))
            self.rejections.reject_error(key, exc)
        return None

    def fetch_current_row(self) -> None:
        """A late or restarted agent asks the orchestrator for its current rows at once."""
        for payload in query_all(self.session, self.keys.gains(self.joint), timeout_s=1.0):
            self._file("gains", payload)

    def wait_for_peers(self, timeout_s: float) -> None:
        """Before the first step, wait until every peer has subscribed (its liveliness token is up).

        Otherwise a peer could publish its step-0 angle before we listen, and the
        run would not be reproducible. A restarted agent finds its peers at once.
        """
        want = {self.keys.alive(f"agent{j}") for j in range(self.n)}
        deadline = time.monotonic() + timeout_s
        while True:
            seen = {str(r.ok.key_expr) for r in self.session.liveliness().get(self.keys.alive("*"), timeout=1.0)
                    if r.ok is not None}
            missing = sorted(want - seen)
            if not missing:
                return
            if time.monotonic() > deadline:
                log.warning("agent %d: peers %s not up after %.0f s; starting anyway", self.joint, missing,
                            timeout_s)
                return
            time.sleep(0.05)

    def _note_if_idle(self) -> None:
        if time.monotonic() - self.last_sense_at > NOTE_EVERY_S:
            log.info("agent %d: no sensing on %s for %.0f s: is `dic plant` running?",
                     self.joint, self.keys.sense(self.joint), NOTE_EVERY_S)
            self.last_sense_at = time.monotonic()

    def run(self) -> None:
        self.fetch_current_row()
        self.wait_for_peers(timeout_s=60.0)
        self.last_sense_at = time.monotonic()
        watchdog = Watchdog(1.0, self._note_if_idle)
        try:
            self._loop()
        finally:
            watchdog.stop()

    def _loop(self) -> None:
        recv = self.sense_sub.recv
        while True:
            payload = recv().payload.to_bytes()
            self.last_sense_at = time.monotonic()
            for item in self.inbox.drain():
                self._file(*item)
            sense = self._file("sense", payload)
            if sense is None:
                continue
            last = self.last_cmd
            if last is not None and sense.k != last.k + 1:
                if sense.k == last.k:  # the plant resent: our command was lost or late
                    self.pub_cmd.put(encode_command(last))
                elif sense.k > last.k + 1:
                    # Lockstep moves one step at a time: a jump is not the plant's (answering it would
                    # make every real step look old). A late duplicate (k < last) is harmless and dropped.
                    self.rejections.reject(self.keys.sense(self.joint),
                                           f"sense for step {sense.k} jumps ahead of step {last.k}")
                continue
            self._answer(sense)

    def _answer(self, sense: Sense) -> None:
        k = sense.k
        needs = self.core.needs(k)
        deadline = time.monotonic() + PEER_WAIT_S
        while needs:
            item = self.inbox.get(timeout_s=0.5)
            if item is not None:
                self._file(*item)
            if time.monotonic() > deadline:
                if any(n.kind == "gains" for n in needs):
                    log.warning("agent %d: still waiting at step %d for %s on %s: is `dic orchestrator` "
                                "running?", self.joint, k, needs[0].describe(), self.keys.gains(self.joint))
                    deadline = time.monotonic() + NOTE_EVERY_S
                else:
                    log.warning("agent %d: step %d proceeds without %s (held values used; the run is "
                                "no longer reproducible)", self.joint, k, ", ".join(n.describe() for n in needs))
                    break
            needs = self.core.needs(k)
        cmd, angle = self.core.step(sense, allow_missing=True)
        if angle is not None:
            # Before the command: peers need it at k+1, and it must not arrive after their sense(k+1).
            self.pub_angle.put(encode_angle(angle))
        self.pub_cmd.put(encode_command(cmd))
        self.last_cmd = cmd
        self.steps += 1


def main(bus: BusOptions, arm: str, joint: int, config_timeout_s: float = 60.0) -> int:
    """Run agent ``joint`` until SIGINT/SIGTERM. Returns the process exit code."""
    install_signal_handlers()
    part = f"agent{joint}"
    session = open_session(bus)
    agent: AgentProcess | None = None
    try:
        cfg = fetch_config(session, Keys(arm), config_timeout_s, part)
        agent = AgentProcess(session, cfg, joint)
        log.info("agent %d up: robot %s, %g Hz control, %g Hz decoupler", joint, cfg.robot, cfg.rate_hz,
                 cfg.decoupler_rate_hz)
        agent.run()
    except Shutdown:
        pass
    finally:
        if agent is not None:
            log.info("agent %d down after %d steps; rejected %s", joint, agent.steps,
                     dict(agent.rejections.counts) or "nothing")
            agent.close()
        session.close()
    return 0
