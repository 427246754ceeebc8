"""A Zenoh client of a running arm: watch the public keys, apply wrenches, `dic set`."""

from __future__ import annotations

import logging
import math
import threading
import time
from bisect import bisect_left, bisect_right
from collections.abc import Callable
from typing import Any

import numpy as np

from dicontrol.bus.interface import Bus, Message
from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus
from dicontrol.common.errors import BusTimeout, DicError, WireError
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.part_stats import AgentStats, PartStats, PlantStats, decode_stats
from dicontrol.protocol.wire import (
    ContactState,
    EePose,
    PlantState,
    StepLimit,
    Wrench,
    WrenchEstimate,
    decode_contact,
    decode_ee,
    decode_map,
    decode_state,
    decode_wrench_estimate,
    encode_map,
    encode_step_limit,
    encode_wrench,
)
from dicontrol.runtime.rejections import Rejections

log = logging.getLogger("dic.client")

MAX_HALVES = 2000  # state or tip pose messages waiting for the other half of their step, kept at most
AWAIT_S = 5.0  # paced, over real processes: how long a read waits for the messages through the horizon [s]
PACE_LEAD_S = 0.05  # a paced client's push or set applies this long after the step it was decided at [s, sim]


def pace_lead_steps(cfg: Any) -> int:
    """Steps between the plant step a paced client decides at and the step its push or set applies at.

    Over real processes the plant may run this far ahead of the client's decision, less one step, and no
    further: enough for the next state the client waits for to reach it through the state link's delays.
    """
    return max(round(PACE_LEAD_S / cfg.dt), cfg.state_period_steps) + state_reach_steps(cfg)


def state_reach_steps(cfg: Any) -> int:
    """Steps the plant must run past step k for a state at or after k to reach a client, at most: a state
    period, and the state link's largest delay."""
    from dicontrol.bus.impaired_bus import delay_allowance_steps

    return cfg.state_period_steps + delay_allowance_steps(cfg.impairment_rules, "state", cfg.dt, len(cfg.q0)) + 1


def _append_bounded(items: list[Any], item: Any, keep: int = 200_000) -> None:
    """Append, dropping the oldest half once ``keep`` are held."""
    items.append(item)
    if len(items) > keep:
        del items[: keep // 2]


def _file_half(pending: dict[int, Any], k: int, half: Any) -> None:
    """Keep one half of step k's pair until the other comes; the oldest filed goes beyond MAX_HALVES."""
    pending[k] = half
    if len(pending) > MAX_HALVES:
        del pending[next(iter(pending))]


class SystemClient:
    """Latest plant/state and plant/ee, a wrench publisher and the set request.

    Attributes:
        history: (PlantState, EePose) pairs of the same step, in arrival order,
            while ``recording`` is True.
    """

    def __init__(
        self,
        bus: BusOptions | Bus,
        arm: str,
        joints: int | None = None,
        cfg: Any = None,
        watch_state: bool = True,
        step: Callable[[], None] | None = None,
        paced: bool = False,
    ) -> None:
        """``cfg``: the system's configuration, if known; its impairments of the ``state`` link then act
        on what this client observes (plant/state and plant/ee delayed, lost... as configured).

        ``bus``: where to reach the arm, or an opened bus of an in-process system (a MemoryNetwork's), with
        ``step`` its lockstep step (InProcessSystem.step): waiting is then stepping the arm, on this
        thread, and every wait's timeout counts simulated seconds, not the wall clock's.

        ``watch_state=False``: only the status and the final statistics (``dic up``, ``dic bench``). The
        plant's state then reaches no one who does not use it: each copy costs the plant a put, the
        router a forward and this process a wake, on a machine whose cores the arm needs.

        ``paced`` (an experiment's client, on a lockstep arm given ``cfg``): what it does to the arm is fixed
        in simulated time. A wait for step k makes step k the client's horizon: it sees the states through
        it and no further, and its pushes and sets name the step ``pace_lead_steps`` after it. Over real
        processes it also holds the plant there (plant/step_limit), so a push always comes before the step it
        names; in one process its own stepping does. So one experiment gives the same numbers both ways."""
        from dicontrol.bus.impaired_bus import impaired_for

        self.keys = Keys(arm)
        self.joints = joints
        self.step, self.dt = step, (cfg.dt if cfg is not None else None)
        if step is not None and (isinstance(bus, BusOptions) or cfg is None):
            raise DicError("a client that steps an in-process arm needs that arm's bus and configuration")
        self.raw_bus: Any = ZenohBus.open(bus, "client") if isinstance(bus, BusOptions) else bus
        self.bus: Any = self.raw_bus if cfg is None else impaired_for(self.raw_bus, cfg, "client")
        self.lockstep_clock = cfg is not None and cfg.mode == "lockstep"
        self.cond = threading.Condition()
        self.state: PlantState | None = None
        self.ee: EePose | None = None
        self.status: dict[str, Any] | None = None
        self.pairs: list[tuple[PlantState, EePose]] = []
        self._pair_steps: list[int] = []  # each pair's step, for pairs_since's search while they come in order
        self._pairs_in_order = True
        self._pending_state: dict[int, PlantState] = {}
        self._pending_ee: dict[int, EePose] = {}
        self.final_stats: dict[str, dict[str, Any]] = {}
        self.rejections = Rejections("client")  # what this client refused, by key, with the last reason
        self.subs = [
            self.bus.subscribe(self.keys.plant_status, self._on_status),
            self.bus.subscribe(self.keys.final_stats("*"), self._on_final_stats),
        ]
        self.watch_state = watch_state
        if watch_state:
            self.subs += [
                self.bus.subscribe(self.keys.plant_state, self._on_state),
                self.bus.subscribe(self.keys.plant_ee, self._on_ee),
            ]
        # With the configuration known: the orchestrator's wrench estimate, and on an arm with surfaces the
        # plant's contact ground truth.
        self.surfaces = len(cfg.environment) if cfg is not None and watch_state else 0
        self.estimate_period = cfg.estimate_period_steps if cfg is not None else None
        self.contacts: list[ContactState] = []
        self.estimates: list[WrenchEstimate] = []
        if cfg is not None and watch_state:
            self.subs.append(self.bus.subscribe(self.keys.wrench_estimate, self._on_estimate))
        if self.surfaces:
            self.subs.append(self.bus.subscribe(self.keys.plant_contact, self._on_contact))
        self.pub_wrench = self.bus.publisher(self.keys.plant_wrench)
        self.paced = paced and self.lockstep_clock
        if paced and not self.paced:
            raise DicError("only a client given a lockstep arm's configuration can pace it")
        self.lead = pace_lead_steps(cfg) if self.paced else 0
        self.reach = state_reach_steps(cfg) if self.paced else 0
        self.horizon: int | None = None  # paced: the newest step this client has waited for and sees
        self.last_push_k: int | None = None  # paced: the step the newest push names
        self.granted = -1  # paced, over real processes: the step limit sent last
        self.pub_limit = self.raw_bus.publisher(self.keys.plant_step_limit) if self.paced and step is None else None
        self._stop = threading.Event()
        self._pump = threading.Thread(target=self._deliver, daemon=True, name="dic-client")
        if step is None:
            self._pump.start()

    def _advance_clock(self) -> None:
        """The impairment layer's clock: the plant's newest step seen (lockstep), or the wall clock."""
        if self.bus is not self.raw_bus:
            if not self.lockstep_clock:
                self.bus.advance_to_time(time.monotonic())
            elif (k := self.bus.passed(self.keys.plant_state)) is not None:
                self.bus.advance_to_step(k)

    def _deliver(self) -> None:
        """The client's driver: hands messages to the handlers below, on this one thread."""
        while not self._stop.is_set():
            self.bus.wait(0.1)
            self._advance_clock()

    def __enter__(self) -> SystemClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._stop.set()
        if self._pump.is_alive():
            self._pump.join(timeout=2.0)
        if self.pub_limit is not None:
            try:  # the arm runs on without this client
                self.pub_limit.put(encode_step_limit(StepLimit(None)))
            finally:
                self.pub_limit.undeclare()
        for s in self.subs:
            s.undeclare()
        self.pub_wrench.undeclare()
        self.bus.close()

    # --- callbacks (Zenoh threads) ------------------------------------------------------

    def _on_state(self, msg: Message) -> None:
        if self.rejections.bad_stamp(msg):
            return
        payload = msg.payload
        try:
            joints = self.joints if self.joints is not None else len(decode_map(payload, "state")["q"])
            st = decode_state(payload, joints)
        except Exception as exc:  # WireError, or a map without q: refused, counted, never used
            self.rejections.reject_error(msg.key, exc)
            return
        with self.cond:
            self.state = st
            ee = self._pending_ee.pop(st.k, None)
            if ee is None:
                _file_half(self._pending_state, st.k, st)
            else:
                self._pair(st, ee)
            self.cond.notify_all()

    def _on_ee(self, msg: Message) -> None:
        if self.rejections.bad_stamp(msg):
            return
        try:
            ee = decode_ee(msg.payload)
        except WireError as exc:
            self.rejections.reject_error(msg.key, exc)
            return
        with self.cond:
            self.ee = ee
            st = self._pending_state.pop(ee.k, None)
            if st is None:
                _file_half(self._pending_ee, ee.k, ee)
            else:
                self._pair(st, ee)
            self.cond.notify_all()

    def _on_contact(self, msg: Message) -> None:
        if self.rejections.bad_stamp(msg):
            return
        try:
            contact = decode_contact(msg.payload, self.surfaces)
        except WireError as exc:
            self.rejections.reject_error(msg.key, exc)
            return
        with self.cond:
            _append_bounded(self.contacts, contact)

    def _on_estimate(self, msg: Message) -> None:
        if self.rejections.bad_stamp(msg):
            return
        try:
            estimate = decode_wrench_estimate(msg.payload)
        except WireError as exc:
            self.rejections.reject_error(msg.key, exc)
            return
        with self.cond:
            _append_bounded(self.estimates, estimate)

    def contacts_since(self, k: int) -> list[ContactState]:
        """The plant's contact messages of steps >= k received so far (an arm with surfaces; paced: through
        the horizon)."""
        last = self._last_seen()
        if self.pub_limit is not None and self.horizon is not None:  # they come beside the states
            self._await_through(self.contacts, self.horizon, "contact")
        with self.cond:
            return [c for c in self.contacts if k <= c.k <= last]

    def estimates_since(self, k: int) -> list[WrenchEstimate]:
        """The orchestrator's wrench estimates of steps >= k received so far (a client given the configuration;
        paced: through the horizon)."""
        last = self._last_seen()
        period = self.estimate_period
        if self.pub_limit is not None and self.horizon is not None and period:  # agent, orchestrator, then here
            self._await_through(self.estimates, self.horizon // period * period, "wrench estimate")
        with self.cond:
            return [e for e in self.estimates if k <= e.k <= last]

    def _await_through(self, items: list[Any], k: int, what: str) -> None:
        """Paced, over real processes: wait (up to AWAIT_S) until ``items`` hold one of step k or later, which
        in one process are there by then; what does not come is left out, and said."""
        try:
            self._wait_until(lambda: bool(items) and items[-1].k >= k, AWAIT_S, None, "")
        except BusTimeout:
            log.warning("client: no %s of step %d or later within %.0f s; reading what came", what, k, AWAIT_S)

    def _pair(self, st: PlantState, ee: EePose) -> None:
        """File a matched state/ee pair (state and ee of one step may arrive in either order)."""
        if self.pairs and st.k < self.pairs[-1][0].k:
            self._pairs_in_order = False  # a state link with jitter: pairs_since filters them all from now on
        self.pairs.append((st, ee))
        self._pair_steps.append(st.k)
        if len(self.pairs) > 200_000:
            del self.pairs[:100_000]
            del self._pair_steps[:100_000]
        for pending in (self._pending_state, self._pending_ee):
            for k in [k for k in pending if k < st.k - 1000]:
                del pending[k]

    def _on_status(self, msg: Message) -> None:
        try:
            status = decode_map(msg.payload, "status")
        except WireError as exc:
            self.rejections.reject_error(msg.key, exc)
            return
        with self.cond:
            self.status = status
            self.cond.notify_all()

    def _on_final_stats(self, msg: Message) -> None:
        try:
            stats = decode_map(msg.payload, "final statistics")
        except WireError as exc:  # counted under the wildcard: forged part names cannot grow the counters
            self.rejections.reject(self.keys.final_stats("*"), f"{msg.key}: {exc}")
            return
        with self.cond:
            self.final_stats[msg.key.split("/")[-2]] = stats
            self.cond.notify_all()

    # --- waiting ------------------------------------------------------------------

    def _wait_until(
        self, ready: Callable[[], bool], timeout_s: float, check: Callable[[], None] | None, what: str
    ) -> None:
        """Wait until ``ready()`` (called under ``self.cond``) holds; BusTimeout naming ``what`` after ``timeout_s``.

        ``check`` (which raises when a part the wait depends on has exited) is called about every
        0.5 s meanwhile, outside the lock (it may itself wait on the bus), so a dead part ends the
        wait at once with its own error, not at the timeout. On an in-process arm the wait steps it, for
        at most ``timeout_s`` of simulated time.
        """
        if self.step is not None:
            self._step_until(ready, timeout_s, what)
            return
        deadline = time.monotonic() + timeout_s
        while True:
            with self.cond:
                slice_end = deadline if check is None else min(deadline, time.monotonic() + 0.5)
                while not ready():
                    left = slice_end - time.monotonic()
                    if left <= 0:
                        break
                    self.cond.wait(left)
                else:
                    return
            if check is not None:
                check()
            if time.monotonic() >= deadline:
                snap = self.rejections.snapshot()
                refused = "; ".join(
                    f"{n} refused on {key} ({snap['last_reason'].get(key)})" for key, n in snap["rejected"].items()
                )
                raise BusTimeout(f"{what} for {timeout_s:.0f} s" + (f"; this client {refused}" if refused else ""))

    def _step_until(self, ready: Callable[[], bool], timeout_s: float, what: str) -> None:
        """In process: step the arm until ``ready()``; BusTimeout after ``timeout_s`` of simulated time."""
        assert self.step is not None and self.dt is not None
        for _ in range(max(1, round(timeout_s / self.dt))):
            self.raw_bus.poll()
            self._advance_clock()
            if ready():
                return
            self.step()
        self.raw_bus.poll()
        self._advance_clock()
        if not ready():
            raise BusTimeout(f"{what} for {timeout_s:.0f} s of simulated time (in process)")

    def wait_pair(
        self, min_k: int, timeout_s: float, check: Callable[[], None] | None = None
    ) -> tuple[PlantState, EePose]:
        """Wait for a state/ee pair at step >= min_k (``check``: see ``_wait_until``).

        Paced: the first such pair to come, which becomes the horizon; at once the horizon's pair if
        min_k is at or before it."""
        if not self.watch_state:
            raise DicError("this client was opened with watch_state=False: it receives no plant/state")
        if self.paced:
            return self._wait_paced(min_k, timeout_s, check)
        self._wait_until(
            lambda: bool(self.pairs) and self.pairs[-1][0].k >= min_k,
            timeout_s,
            check,
            f"no plant/state at step >= {min_k} on {self.keys.plant_state}: "
            "is `dic plant` running and connected to the router? Waited",
        )
        with self.cond:
            return self.pairs[-1]

    def _wait_paced(self, min_k: int, timeout_s: float, check: Callable[[], None] | None) -> tuple[PlantState, EePose]:
        with self.cond:
            if self.horizon is not None and min_k <= self.horizon:
                return next(p for p in reversed(self.pairs) if p[0].k == self.horizon)

        def ready() -> bool:
            return bool(self.pairs) and self.pairs[-1][0].k >= min_k

        what = (
            f"no plant/state at step >= {min_k} on {self.keys.plant_state}: is `dic plant` running and "
            "connected to the router? Waited"
        )
        if self.pub_limit is None:  # in one process: the wait steps the arm
            self._wait_until(ready, timeout_s, check, what)
        else:
            self._wait_holding(ready, min_k, timeout_s, check, what)
        with self.cond:
            first = self.pairs[-1]
            for pair in reversed(self.pairs):  # the first to come of those at or after min_k
                if pair[0].k < min_k:
                    break
                first = pair
            self.horizon = first[0].k
            return first

    def _wait_holding(
        self, ready: Callable[[], bool], min_k: int, timeout_s: float, check: Callable[[], None] | None, what: str
    ) -> None:
        """Over real processes: grant the plant the steps through min_k's lead, and wait for ``ready``."""
        assert self.pub_limit is not None
        if self.granted < min_k + self.reach:  # else the plant may go far enough already: one limit per stretch
            self._grant(min_k + self.lead - 1)
        deadline = time.monotonic() + timeout_s
        while True:
            try:
                self._wait_until(ready, max(0.0, min(1.0, deadline - time.monotonic())), check, what)
                return
            except BusTimeout:
                if time.monotonic() >= deadline:
                    raise
                # The state link lost or held every state up to the limit: let the plant go on (a push decided
                # next may then come late: the plant counts it, late_pushes).
                reached = self.raw_bus.passed(self.keys.plant_state)
                if reached is None:
                    self._grant_past_the_plant()
                elif reached >= self.granted:
                    self._grant(self.granted + self.lead)

    def _grant_past_the_plant(self) -> None:
        """No state came yet: on an arm that was already running, the first limit may have reached the plant
        before this client's subscription did, so the plant holds beyond it and sends nothing more. Ask where
        it is, and grant the lead past that (the plant stays held, a state comes)."""
        try:
            plant = self.stats("plant", timeout_s=0.5)
        except (BusTimeout, WireError):
            return  # no plant answers yet: the wait goes on, and its timeout names what is missing
        if isinstance(plant, PlantStats):
            self._grant(plant.k + self.lead)

    def _grant(self, through: int) -> None:
        """Over real processes: let the plant run through step ``through`` (once it has the newest push)."""
        if self.pub_limit is not None and through > self.granted:
            self.granted = through
            self.pub_limit.put(encode_step_limit(StepLimit(through, self.last_push_k)))

    def _named_step(self) -> int | None:
        """Paced: the step a push or set decided now applies at (None before the first wait: at once)."""
        return None if not self.paced or self.horizon is None else self.horizon + self.lead

    def wait_sim_time(self, t: float, timeout_s: float) -> PlantState:
        """Wait until the plant's state says its simulation time has reached ``t`` [s]."""
        if self.paced:
            assert self.dt is not None  # a paced client has the configuration
            return self.wait_pair(math.ceil(t / self.dt - 1e-9), timeout_s)[0]
        self._wait_until(
            lambda: bool(self.pairs) and self.pairs[-1][0].t >= t,
            timeout_s,
            None,
            f"the simulation did not reach t = {t:.3f} s on {self.keys.plant_state}: is the plant running? Waited",
        )
        with self.cond:
            return self.pairs[-1][0]

    def pairs_since(self, k: int) -> list[tuple[PlantState, EePose]]:
        """The (state, ee) pairs of steps >= k received so far (paced: through the horizon only)."""
        last = self._last_seen()
        with self.cond:
            if not self._pairs_in_order:
                return [p for p in self.pairs if k <= p[0].k <= last]
            steps = self._pair_steps  # in order: the same pairs, found by bisection instead of a scan of all
            return self.pairs[bisect_left(steps, k) : len(steps) if last == math.inf else bisect_right(steps, last)]

    def _last_seen(self) -> float:
        return math.inf if not self.paced or self.horizon is None else self.horizon

    def wait_finished(self, timeout_s: float, check: Callable[[], None] | None = None) -> dict[str, Any]:
        """Wait for the plant's final status (``check``: see ``_wait_until``)."""
        self._wait_until(
            lambda: self.status is not None,
            timeout_s,
            check,
            f"the plant did not report on {self.keys.plant_status}; waited",
        )
        with self.cond:
            assert self.status is not None
            return self.status

    # --- commands -----------------------------------------------------------------

    def set_wrench(self, force: np.ndarray | list[float], torque: np.ndarray | list[float]) -> None:
        """Push the arm: from now on, or (paced) from ``pace_lead_steps`` after the horizon."""
        f = [float(v) for v in force]
        t = [float(v) for v in torque]
        k = self._named_step()
        if k is not None:
            self.last_push_k = k
        self.pub_wrench.put(encode_wrench(Wrench((f[0], f[1], f[2]), (t[0], t[1], t[2]), k)), stamp=k)

    def set(self, **request: Any) -> dict[str, Any]:
        """Send a `dic set` request; return the reply, raise DicError if it was refused or nobody can answer."""
        if not self.bus.alive(self.keys.alive("orchestrator"), timeout_s=2.0):
            raise DicError(
                f"the orchestrator is not running (no liveliness token {self.keys.alive('orchestrator')}): "
                "the agents keep their last rows meanwhile; start it again (`dic orchestrator`; "
                "`dic up --restart` does it by itself) and repeat the request"
            )
        at_k = self._named_step()
        if at_k is not None:
            request = {**request, "at_k": at_k}
        replies = self.bus.query(self.keys.set_request, payload=encode_map(request), timeout_s=5.0)
        if not replies:
            raise BusTimeout(
                f"no reply on {self.keys.set_request} within 5 s: is `dic orchestrator` running? (Under "
                "the secure profile only the operator role may ask: --zenoh-config DIR/<arm>/operator.json5)"
            )
        reply = decode_map(replies[0].payload, "set reply")
        if not reply.get("ok"):
            raise DicError(f"the orchestrator refused the change: {reply.get('error')}")
        return reply

    def stats(self, part: str, timeout_s: float = 2.0) -> PartStats:
        """The live statistics of ``part`` ("plant", "orchestrator", "agent<i>"), decoded and checked; BusTimeout
        when it does not answer, WireError when its answer is malformed."""
        replies = self.bus.query(self.keys.stats(part), timeout_s=timeout_s)
        if not replies:
            raise BusTimeout(f"no reply on {self.keys.stats(part)} within {timeout_s:.0f} s")
        return decode_stats(part, replies[0].payload)

    def plant_stats(self, timeout_s: float = 2.0) -> PlantStats:
        """The plant's live statistics (``stats("plant")``, typed as the plant's)."""
        stats = self.stats("plant", timeout_s)
        assert isinstance(stats, PlantStats)  # decode_stats("plant", ...) gives nothing else
        return stats

    def agent_stats(self, joint: int, timeout_s: float = 2.0) -> AgentStats:
        """Agent ``joint``'s live statistics (``stats("agent<joint>")``, typed as an agent's)."""
        stats = self.stats(f"agent{joint}", timeout_s)
        assert isinstance(stats, AgentStats)  # decode_stats("agent<i>", ...) gives nothing else
        return stats

    def all_stats(self, timeout_s: float = 2.0) -> dict[str, PartStats]:
        """Every part's live statistics, by part name (a malformed answer is refused and counted)."""
        out: dict[str, PartStats] = {}
        for reply in self.bus.query(self.keys.stats_all, timeout_s=timeout_s):
            part = reply.key.split("/")[-1]
            try:
                out[part] = decode_stats(part, reply.payload)
            except WireError as exc:
                self.rejections.reject(self.keys.stats("*"), f"{reply.key}: {exc}")
                continue
        return out


def running_config(opts: BusOptions, arm: str, who: str, timeout_s: float = 5.0) -> Any:
    """The configuration of the arm running at ``opts``, as its orchestrator serves it and a part would check it
    (same protocol version and model file); raises BusTimeout naming the key when no arm answers."""
    from dicontrol.runtime.lifecycle import fetch_config

    bus = ZenohBus.open(opts, who)
    try:
        return fetch_config(bus, Keys(arm), timeout_s, who)
    finally:
        bus.close()
