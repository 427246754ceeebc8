"""The orchestrator: serves the configuration, schedules and distributes gain rows.

Gain rows (Z_theta = J^T Z_c J split by row) are computed from the agents'
angles at basis steps (``joint/<i>/basis_angle``, sent at those steps only) and
apply at multiples of the schedule period (see gain_schedule.py). ``dic set`` requests arrive as queries on
``orchestrator/set`` and take effect at the next row distributed.
"""

from __future__ import annotations

import logging
import threading
from dataclasses import replace
from typing import Any

import numpy as np

from coupler.wrench_estimate import estimate_wrench
from dicontrol.bus.interface import Bus, Message
from dicontrol.common.errors import DicError
from dicontrol.config.system_config import SystemConfig
from dicontrol.model.arm_file import served_files
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.mujoco_model import model_facts, model_sha256
from dicontrol.model.robots import get_robot
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.part_stats import (
    DesiredImpedance,
    EstimatedWrench,
    OrchestratorStats,
    encode_stats,
    links_of,
    stats_to_map,
)
from dicontrol.protocol.wire import (
    PROTOCOL_VERSION,
    ExternalTorque,
    GainRow,
    WrenchEstimate,
    decode_angle,
    decode_external_torque,
    decode_set_request,
    encode_gains,
    encode_map,
    encode_wrench_estimate,
)
from dicontrol.runtime.rejections import Rejections
from orchestrator.gain_schedule import Desired, gain_rows
from orchestrator.posture import solve_pose

log = logging.getLogger("dic.orchestrator")

# Basis steps whose angles are partly in, kept at most: one that never completes (an agent down, an
# angle lost, or one claiming a step the arm will reach only much later) must not make the
# orchestrator grow; the one added to least recently is given up first.
MAX_PENDING_BASES = 64


MAX_PENDING_SETS = 64  # accepted dic set requests waiting for the step they name, kept at most


class Orchestrator:
    def __init__(self, bus: Bus, cfg: SystemConfig) -> None:
        self.bus, self.cfg = bus, cfg
        self.keys = Keys(cfg.arm)
        self.spec = get_robot(cfg.robot)
        self.model = ArmModel(self.spec)
        self.n = self.spec.joints
        self.schedule_period = cfg.schedule_period_steps
        self.lead = cfg.schedule_lead_steps
        self.lock = threading.Lock()
        self.desired = Desired.from_config(cfg)  # the newest requested (a request changes what it says)
        self.in_force = (self.desired, 0)  # what the rows are computed with, and the set_count they carry
        # Accepted requests not in force yet: (the first basis step they apply from, desired, set_count).
        self.pending_sets: list[tuple[int, Desired, int]] = []
        self.late_sets = 0  # requests that named a step whose rows were already out (applied from the next)
        self.rejections = Rejections("orchestrator")
        self.samples: dict[int, dict[int, float]] = {}  # basis step -> the joints' angles in so far
        self.evicted_bases = 0  # basis steps given up (beyond MAX_PENDING_BASES, least recently added to first)
        self.version = 1
        self.set_count = 0  # dic set requests accepted; rows carry it so that agents smooth the change
        # What a part fetches at start: the configuration, the protocol version and the model's hash,
        # so that a part of another version, or with another model file, refuses to join.
        copy = served_files(cfg.robot)  # a settings-file arm: its files, for hosts that have none
        self.served_config = encode_map(
            {
                **cfg.to_dict(),
                "protocol": PROTOCOL_VERSION,
                "model_sha256": model_sha256(self.spec),
                **({"arm_files": copy} if copy else {}),
            }
        )
        self.rows = gain_rows(self.model, self.desired, np.array(cfg.start_posture), self.version, 0, cfg.dt)
        # The row in force may be the one before the newest (which applies in the future):
        # a restarted agent is given both.
        self.previous_rows: list[GainRow] = []
        self.distributions = 1
        self.pubs = [bus.publisher(self.keys.gains(i)) for i in range(self.n)]
        self.angle_index = {self.keys.basis_angle(i): i for i in range(self.n)}
        self.decls: list[Any] = [bus.subscribe(self.keys.basis_angle("*"), self.on_angle)]
        # The wrench estimate: every joint's external torque of one step, combined (J^-T tau_ext).
        self.external_index = {self.keys.external_torque(i): i for i in range(self.n)}
        self.external: dict[int, dict[int, ExternalTorque]] = {}  # step -> the joints' in so far
        self.estimate: WrenchEstimate | None = None
        self.estimate_residual: list[float] = []
        self.estimates = 0
        self.pub_estimate = bus.publisher(self.keys.wrench_estimate)
        self.decls.append(bus.subscribe(self.keys.external_torque("*"), self.on_external_torque))
        self.decls.append(bus.serve(self.keys.config, self._on_config, reads_payload=False))
        self.decls += [bus.serve(self.keys.gains(i), self._on_gains_query, reads_payload=False) for i in range(self.n)]
        self.decls.append(bus.serve(self.keys.set_request, self._on_set))
        self.decls.append(
            bus.serve(
                self.keys.stats("orchestrator"),
                lambda key, _: [(key, encode_stats(self.stats()))],
                reads_payload=False,
            )
        )
        self.decls.append(bus.declare_token(self.keys.alive("orchestrator")))
        self._publish(self.rows, 0)

    def snapshot(self) -> dict[str, Any]:
        """The statistics' wire map (``stats()`` as `stats/orchestrator` answers it)."""
        return stats_to_map(self.stats())

    def stats(self) -> OrchestratorStats:
        """The orchestrator's statistics now."""
        rejections = self.rejections.snapshot()
        estimate = self.estimate
        return OrchestratorStats(
            part=rejections["part"],
            rejected=rejections["rejected"],
            last_reason=rejections["last_reason"],
            version=self.version,
            distributions=self.distributions,
            set_count=self.set_count,
            pending_bases=len(self.samples),
            pending_sets=len(self.pending_sets),
            late_sets=self.late_sets,
            evicted_bases=self.evicted_bases,
            estimates=self.estimates,
            wrench_estimate=None
            if estimate is None
            else EstimatedWrench(
                estimate.k,
                tuple(float(v) for v in estimate.force),
                tuple(float(v) for v in estimate.torque),
                tuple(float(v) for v in self.estimate_residual),
            ),
            links=links_of(self.bus.counters()),
            desired=DesiredImpedance(
                tuple(float(v) for v in self.desired.stiffness),
                tuple(float(v) for v in self.desired.damping),
                tuple(float(v) for v in self.desired.q_d),
                bool(self.desired.decoupler),
            ),
        )

    def close(self) -> None:
        for d in self.decls:
            d.undeclare()
        for p in [*self.pubs, self.pub_estimate]:
            p.undeclare()

    # --- queryables (transport threads: never block) -------------------------------------

    def _on_config(self, key: str, payload: bytes) -> list[tuple[str, bytes]]:
        return [(self.keys.config, self.served_config)]

    def _on_gains_query(self, key: str, payload: bytes) -> list[tuple[str, bytes]]:
        with self.lock:
            rows = [*self.previous_rows, *self.rows]
        return [(self.keys.gains(row.joint), encode_gains(row)) for row in rows if key == self.keys.gains(row.joint)]

    def _on_set(self, key: str, payload: bytes) -> list[tuple[str, bytes]]:
        reply: dict[str, Any]
        try:
            request = decode_set_request(payload)
            with self.lock:
                d = self.desired
            if "pose" in request:  # solved outside the lock (Newton solves): the rows go on meanwhile
                solved = solve_pose(self.model, request["pose"], np.array(d.q_d), model_facts(self.spec).joint_limits)
                request["q0"] = tuple(float(v) for v in solved)
            with self.lock:
                if self.desired is not d:
                    raise DicError("another dic set request changed the arm meanwhile: send this one again")
                if len(self.pending_sets) >= MAX_PENDING_SETS:
                    raise DicError(f"{MAX_PENDING_SETS} accepted requests already wait for their steps")
                candidate = replace(
                    self.cfg,
                    stiffness=request.get("stiffness", d.stiffness),
                    damping=request.get("damping", d.damping),
                    q0=request.get("q0", d.q_d),
                    decoupler=request.get("decoupler", d.decoupler),
                )
                self.desired = Desired.from_config(candidate)  # keeps the correction and path settings
                self.set_count += 1
                from_basis, effective_k = self._first_basis(request.get("at_k"))
                self.pending_sets.append((from_basis, self.desired, self.set_count))
            log.info("set %s: effective from step %d", request, effective_k)
            a = self.cfg.set_filter_per_step
            # the agents reach a change through their first-order filter: 63 % after 1/a steps
            reply = {
                "ok": True,
                "effective_k": effective_k,
                "filter_per_step": a,
                "time_constant_s": self.cfg.dt / a if a < 1 else 0.0,
                **({"q0": list(request["q0"])} if "pose" in request else {}),
            }
        except Exception as exc:  # WireError/ConfigError, or anything unforeseen: refused, with the reason
            self.rejections.reject_error(self.keys.set_request, exc)
            reply = {"ok": False, "error": self.rejections.last_reason[self.keys.set_request]}
        return [(self.keys.set_request, encode_map(reply))]

    def _first_basis(self, at_k: int | None) -> tuple[int, int]:
        """The basis step a request applies from, and the step its rows apply at (under the lock).

        With ``at_k`` (the plant step the request names): the first basis step at or after it, unless the
        rows of that basis are already out (a late request, counted): then, as without it, the next basis.
        """
        newest = self.rows[0].k_apply
        if at_k is not None:
            basis = -(-(at_k + self.lead) // self.schedule_period) * self.schedule_period - self.lead
            if basis + self.lead > newest:
                return basis, basis + self.lead
            self.late_sets += 1
        return 0, newest + self.schedule_period

    def _promote_sets(self, step: int) -> tuple[Desired, int]:
        """What the rows of basis ``step`` are computed with: every pending request due by then (under the lock)."""
        while self.pending_sets and self.pending_sets[0][0] <= step:
            _, desired, count = self.pending_sets.pop(0)
            self.in_force = (desired, count)
        return self.in_force

    # --- main loop -----------------------------------------------------------------

    def _publish(self, rows: list[GainRow], basis_step: int) -> None:
        """Rows are stamped with the step of the posture they were computed from (when they were sent)."""
        for row, pub in zip(rows, self.pubs, strict=True):
            pub.put(encode_gains(row), stamp=basis_step)

    def on_angle(self, msg: Message) -> bool:
        """An agent's basis angle; once every joint's of one basis step is in, the next rows are computed and sent.

        The step is the message's stamp (the plant step the agent published it at), which is
        the sample's own step unless an impairment delayed that agent's sensing. An angle of a
        step that is not a basis step is refused (agents send only those on this key).
        """
        joint = self.angle_index.get(msg.key)
        if joint is None:  # counted under the wildcard: foreign keys cannot grow the counters without bound
            self.rejections.reject(self.keys.basis_angle("*"), f"{msg.key} is not a basis angle key of this arm")
            return False
        if self.rejections.bad_stamp(msg):
            return False
        try:
            a = decode_angle(msg.payload)
        except Exception as exc:  # WireError, or a decoder bug: either way never used
            self.rejections.reject_error(msg.key, exc)
            return False
        step = a.k if msg.stamp is None else msg.stamp
        if not self.cfg.is_basis_step(step):
            self.rejections.reject(
                msg.key,
                f"step {step} is not a basis step (every {self.schedule_period} steps, {self.lead} before a multiple)",
            )
            return False
        if step + self.lead <= self.rows[0].k_apply:  # a basis already scheduled from (a duplicate, a late one)
            return True
        got = self.samples.pop(step, {})
        got[joint] = a.q
        self.samples[step] = got  # last in the dict: the most recently added to
        if len(self.samples) > MAX_PENDING_BASES:
            # The basis added to least recently goes: one an outage left partial, or one claiming a step
            # far ahead, and never the basis the agents are publishing now.
            del self.samples[next(iter(self.samples))]
            self.evicted_bases += 1
        if len(got) == self.n:
            del self.samples[step]
            for old in [s for s in self.samples if s < step]:
                del self.samples[old]
            q = np.array([got[i] for i in range(self.n)])
            with self.lock:
                self.version += 1
                self.previous_rows = self.rows
                desired, count = self._promote_sets(step)
                self.rows = gain_rows(self.model, desired, q, self.version, step + self.lead, self.cfg.dt, count)
                self.distributions += 1
            self._publish(self.rows, step)
        return True

    def on_external_torque(self, msg: Message) -> bool:
        """A joint's external torque; once every joint's of one step is in, the wrench estimate is published."""
        joint = self.external_index.get(msg.key)
        if joint is None:
            self.rejections.reject(
                self.keys.external_torque("*"), f"{msg.key} is not an external torque key of this arm"
            )
            return False
        if self.rejections.bad_stamp(msg):
            return False
        try:
            e = decode_external_torque(msg.payload)
        except Exception as exc:  # WireError, or a decoder bug: never used
            self.rejections.reject_error(msg.key, exc)
            return False
        # rows apply at most a schedule period after their posture
        ahead = self.rows[0].k_apply + 4 * self.schedule_period
        if e.k > ahead:
            self.rejections.reject(
                msg.key,
                f"external torque for step {e.k}, beyond step {ahead}: further ahead of "
                "the newest gain rows than any agent's sensing can be",
            )
            return False
        got = self.external.pop(e.k, {})
        got[joint] = e
        self.external[e.k] = got
        if len(self.external) > MAX_PENDING_BASES:  # as for the bases: a step that never completes goes
            del self.external[next(iter(self.external))]
        if len(got) < self.n:
            return True
        for old in [s for s in self.external if s <= e.k]:
            del self.external[old]
        if self.estimate is not None and e.k <= self.estimate.k:
            return True  # an older step completed late: the newer estimate stands
        q = np.array([got[i].q for i in range(self.n)])
        tau = np.array([got[i].tau for i in range(self.n)])
        wrench, residual = estimate_wrench(self.model.task_jacobian(q), self.model.task_space, tau)
        est = WrenchEstimate(
            e.k,
            e.t,
            (float(wrench[0]), float(wrench[1]), float(wrench[2])),
            (float(wrench[3]), float(wrench[4]), float(wrench[5])),
        )
        self.estimate, self.estimate_residual = est, residual.tolist()
        self.estimates += 1
        self.pub_estimate.put(encode_wrench_estimate(est), stamp=e.k)
        return True

    def run(self) -> None:
        """The orchestrator's driver: deliver messages as they come (it has no clock of its own)."""
        while True:
            self.bus.wait(1.0)
