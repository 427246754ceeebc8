"""The orchestrator process: serves the configuration, schedules and distributes gain rows.

Gain rows (Z_theta = J^T Z_c J split by row) are computed from the agents'
published angles at basis steps and apply at multiples of the schedule period
(see gain_schedule.py). ``dic set`` requests arrive as queries on
``orchestrator/set`` and take effect at the next row distributed.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import replace
from typing import Any

import numpy as np
import zenoh

from dic_common.arm_model import ArmModel
from dic_common.bus import BusOptions, Inbox, Rejections, open_session, serve_stats
from dic_common.config import SystemConfig
from dic_common.keys import Keys
from dic_common.lifecycle import Shutdown, install_signal_handlers
from dic_common.robots import get_robot
from dic_common.wire import GainRow, decode_angle, decode_set_request, encode_gains, encode_map
from orchestrator.gain_schedule import Desired, gain_rows, schedule_lead_steps

log = logging.getLogger("dic.orchestrator")


class Orchestrator:
    def __init__(self, session: zenoh.Session, cfg: SystemConfig) -> None:
        self.session, self.cfg = session, cfg
        self.keys = Keys(cfg.arm)
        self.spec = get_robot(cfg.robot)
        self.model = ArmModel(self.spec)
        self.n = self.spec.joints
        self.S = cfg.schedule_period_steps
        self.lead = schedule_lead_steps(cfg)
        self.lock = threading.Lock()
        self.desired = Desired.from_config(cfg)
        self.rejections = Rejections("orchestrator")
        self.inbox = Inbox()
        self.samples: dict[int, dict[int, float]] = {}
        self.version = 1
        self.rows = gain_rows(self.model, self.desired, np.array(cfg.start_posture), self.version, 0, cfg.dt)
        # The row in force may be the one before the newest (which applies in the future):
        # a restarted agent is given both.
        self.previous_rows: list[GainRow] = []
        self.distributions = 1
        self.pubs = [session.declare_publisher(self.keys.gains(i)) for i in range(self.n)]
        self.decls: list[Any] = [
            session.declare_subscriber(self.keys.angle(i), self.inbox.callback(str(i))) for i in range(self.n)
        ]
        self.decls.append(session.declare_queryable(self.keys.config, self._on_config))
        self.decls += [session.declare_queryable(self.keys.gains(i), self._on_gains_query) for i in range(self.n)]
        self.decls.append(session.declare_queryable(self.keys.set_request, self._on_set))
        self.decls.append(serve_stats(session, self.keys.stats("orchestrator"), self.snapshot))
        self._publish(self.rows)

    def snapshot(self) -> dict[str, Any]:
        snap = self.rejections.snapshot()
        snap.update(version=self.version, distributions=self.distributions,
                    desired={"stiffness": list(self.desired.stiffness), "damping": list(self.desired.damping),
                             "q0": list(self.desired.q_d), "decoupler": self.desired.decoupler})
        return snap

    def close(self) -> None:
        for d in self.decls:
            d.undeclare()
        for p in self.pubs:
            p.undeclare()

    # --- queryables (Zenoh threads: never block) -------------------------------------

    def _on_config(self, query: zenoh.Query) -> None:
        query.reply(self.keys.config, encode_map(self.cfg.to_dict()))

    def _on_gains_query(self, query: zenoh.Query) -> None:
        key = str(query.key_expr)
        for row in [*self.previous_rows, *self.rows]:
            if key == self.keys.gains(row.joint):
                query.reply(key, encode_gains(row))

    def _on_set(self, query: zenoh.Query) -> None:
        reply: dict[str, Any]
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            request = decode_set_request(payload)
            with self.lock:
                d = self.desired
                candidate = replace(self.cfg, stiffness=request.get("stiffness", d.stiffness),
                                    damping=request.get("damping", d.damping), q0=request.get("q0", d.q_d),
                                    decoupler=request.get("decoupler", d.decoupler))
                self.desired = Desired.from_config(candidate)  # keeps the correction and path settings
                effective_k = self.rows[0].k_apply + self.S
            log.info("set %s: effective from step %d", request, effective_k)
            reply = {"ok": True, "effective_k": effective_k}
        except Exception as exc:  # WireError/ConfigError, or anything unforeseen: refused, with the reason
            self.rejections.reject_error(self.keys.set_request, exc)
            reply = {"ok": False, "error": self.rejections.last_reason[self.keys.set_request]}
        query.reply(self.keys.set_request, encode_map(reply))

    # --- main loop -----------------------------------------------------------------

    def _publish(self, rows: list[GainRow]) -> None:
        for row, pub in zip(rows, self.pubs, strict=False):
            pub.put(encode_gains(row))

    def is_basis_step(self, k: int) -> bool:
        return (k + self.lead) % self.S == 0

    def on_angle(self, joint: int, payload: bytes) -> None:
        try:
            a = decode_angle(payload)
        except Exception as exc:  # WireError, or a decoder bug: either way never used
            self.rejections.reject_error(self.keys.angle(joint), exc)
            return
        if not self.is_basis_step(a.k) or a.k + self.lead <= self.rows[0].k_apply:
            return
        got = self.samples.setdefault(a.k, {})
        got[joint] = a.q
        if len(got) == self.n:
            del self.samples[a.k]
            for old in [s for s in self.samples if s < a.k]:
                del self.samples[old]
            q = np.array([got[i] for i in range(self.n)])
            with self.lock:
                self.version += 1
                self.previous_rows = self.rows
                self.rows = gain_rows(self.model, self.desired, q, self.version, a.k + self.lead, self.cfg.dt)
                self.distributions += 1
                self._publish(self.rows)

    def run(self) -> None:
        while True:
            item = self.inbox.get(timeout_s=1.0)
            if item is not None:
                self.on_angle(int(item[0]), item[1])


def main(bus: BusOptions, cfg: SystemConfig) -> int:
    """Serve ``cfg`` and schedule gains until SIGINT/SIGTERM."""
    install_signal_handlers()
    session = open_session(bus)
    orch: Orchestrator | None = None
    try:
        orch = Orchestrator(session, cfg)
        log.info("orchestrator up: robot %s, arm %s, K_x %s, B_x %s, decoupler %s, scheduling at %g Hz",
                 cfg.robot, cfg.arm, list(cfg.stiffness), [round(b, 2) for b in cfg.damping],
                 "on" if cfg.decoupler else "off", cfg.schedule_rate_hz)
        orch.run()
    except Shutdown:
        pass
    finally:
        if orch is not None:
            orch.close()
        session.close()
    return 0
