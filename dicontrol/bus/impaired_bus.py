"""The impairment layer: a bus on a bus that delays, drops, duplicates and reorders what it receives.

It sits on the receiving side of each part, so it works on Zenoh and in memory
alike, and a link's fates are drawn by the receiver in the order its sender sent
(one publisher per key, delivered in order by both transports).

Time: in lockstep (``unit_s`` = the control period) the clock is the receiver's
control step and a message stamped k with a drawn delay d is delivered at step
k + round(d / dt): the data each step uses are fixed by the seed, and an
impaired run is reproducible bit for bit. In real time (``unit_s`` None) the clock
is the monotonic wall clock and delays count from arrival. Messages due are
handed to the part's handlers when the driver calls ``advance(now)``.

``passed(key)`` is the inner bus's: a message held or dropped here has still gone
through the link, which is what a lockstep wait must know so that a loss costs no
wall-clock time (the receiver holds or extrapolates, as it would in real time).
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections.abc import Callable
from typing import Any

from dicontrol.bus.interface import Bus, Handler, Message, QueryHandler
from dicontrol.config.impairments import LinkImpairment, Rule, Stream, resolve

LinkOf = Callable[[str], "tuple[str, int | None, int | None] | None"]
"""Names the link of a received key: (link, src, dst), or None for keys never impaired."""


class ImpairedBus:
    """Impairs the links ``rules`` select on the receiving side of ``inner``."""

    def __init__(self, inner: Bus, rules: tuple[Rule, ...], seed: int, link_of: LinkOf, unit_s: float | None) -> None:
        self.inner, self.rules, self.seed = inner, rules, seed
        self.name = inner.name
        self.link_of = link_of
        self.unit_s = unit_s
        self.now: float = -1.0 if unit_s is not None else time.monotonic()
        # Everything per received key: one publisher each, so one stream of fates each.
        self.streams: dict[str, Stream | None] = {}
        self.labels: dict[str, str] = {}
        self.last_stamp: dict[tuple[str, str | None], int] = {}  # by (key, sender session)
        self.last_due: dict[str, float] = {}
        self.held: list[tuple[float, int, Handler, Message]] = []
        self._seq = itertools.count()
        self.newest_delivered: dict[str, int] = {}

    def _stream(self, key: str) -> Stream | None:
        """The fates of one key (one publisher), or None where no rule impairs its link."""
        if key not in self.streams:
            link = self.link_of(key)
            imp = None if link is None else resolve(self.rules, *link)
            if link is None or imp is None or imp.is_none:
                self.streams[key] = None
            else:
                label = "/".join("*" if v is None else str(v) for v in link)
                if link[0] == "state":  # plant/state and plant/ee share the link: count them apart
                    label = f"state/{key.rsplit('/', 1)[-1]}"
                self.labels[key] = label
                # Seeded without the arm's id (keys are dic/<arm>/...): the same run under another --arm
                # draws the same fates.
                self.streams[key] = Stream(imp, self.seed, f"{label}@{key.split('/', 2)[-1]}")
        return self.streams[key]

    def _arrive(self, msg: Message, handler: Handler) -> bool | None:
        """Take ``msg`` through its link's impairment; what the handler said of it when it was delivered at once
        and alone (False: refused, so its stamp does not count as passed), else None (held or dropped: passed)."""
        stream = self._stream(msg.key)
        if stream is None:
            return handler(msg)
        key = msg.key
        if msg.stamp is not None:
            sender = (key, msg.source)  # one sender's resends: another sender's stamps are not this one's
            last = self.last_stamp.get(sender)
            if last is not None and msg.stamp <= last:
                # A lockstep resend of a step already through this link: the original is in flight or was
                # dropped, and letting the copy through early would make the run depend on wall-clock stalls.
                return None
            self.last_stamp[sender] = msg.stamp
        if self.unit_s is not None:
            sent = float(msg.stamp) if msg.stamp is not None else self.now
        else:
            sent = time.monotonic()
        fates = stream.fate()
        said: list[bool | None] = []
        for delay in fates:
            due = sent + (round(delay / self.unit_s) if self.unit_s is not None else delay)
            if not stream.imp.reorder:
                due = max(due, self.last_due.get(key, due))
                self.last_due[key] = due
            now = self.now if self.unit_s is not None else time.monotonic()
            if due <= now:
                said.append(self._deliver(handler, msg, stream))
            else:
                heapq.heappush(self.held, (due, next(self._seq), handler, msg))
        return said[0] if len(fates) == 1 and said else None

    def _deliver(self, handler: Handler, msg: Message, stream: Stream) -> bool | None:
        stream.delivered += 1
        if msg.stamp is not None:
            newest = self.newest_delivered.get(msg.key, -1)
            if msg.stamp < newest:
                stream.late += 1  # overtaken by a newer one: the receiver will ignore it
            else:
                self.newest_delivered[msg.key] = msg.stamp
        return handler(msg)

    # --- the Bus interface --------------------------------------------------------------------

    def advance_to_step(self, k: int) -> None:
        if self.unit_s is None:
            raise TypeError("a real-time impairment layer keeps the wall clock: advance_to_time(time.monotonic())")
        self._release(k)

    def advance_to_time(self, t_s: float) -> None:
        if self.unit_s is not None:
            raise TypeError("a lockstep impairment layer keeps the control step: advance_to_step(k)")
        self._release(t_s)

    def _release(self, now: float) -> None:
        """Deliver what is due by ``now`` (the layer's clock: a step, or monotonic seconds)."""
        self.now = now
        held = self.held
        while held and held[0][0] <= now:
            _, _, handler, msg = heapq.heappop(held)
            stream = self.streams[msg.key]
            assert stream is not None
            self._deliver(handler, msg, stream)

    def subscribe(self, key_expr: str, handler: Handler, hot: bool = False) -> Any:
        return self.inner.subscribe(key_expr, lambda msg: self._arrive(msg, handler), hot=hot)

    def counters(self) -> dict[str, dict[str, int]]:
        return {self.labels[key]: s.counts() for key, s in sorted(list(self.streams.items())) if s is not None}

    def publisher(self, key: str) -> Any:
        return self.inner.publisher(key)

    def serve(self, key: str, handler: QueryHandler, reads_payload: bool = True) -> Any:
        return self.inner.serve(key, handler, reads_payload)

    def query(self, key_expr: str, payload: bytes | None = None, timeout_s: float = 1.0) -> list[Message]:
        return self.inner.query(key_expr, payload, timeout_s)

    def declare_token(self, key: str) -> Any:
        return self.inner.declare_token(key)

    def alive(self, key_expr: str, timeout_s: float = 1.0) -> set[str]:
        return self.inner.alive(key_expr, timeout_s)

    def watch_alive(self, key_expr: str, on_change: Any) -> Any:
        return self.inner.watch_alive(key_expr, on_change)  # liveliness is not a link: never impaired

    def poll(self) -> int:
        return self.inner.poll()

    def wait(self, timeout_s: float) -> int:
        return self.inner.wait(timeout_s)

    def wait_hot(self) -> None:
        self.inner.wait_hot()

    def passed(self, key: str) -> int | None:
        return self.inner.passed(key)

    def close(self) -> None:
        self.inner.close()


def delay_allowance_steps(rules: tuple[Rule, ...], link: str, dt: float, joints: int) -> int:
    """Largest delay the combined rules give any ``link`` of the arm [control steps] (how far a held
    sample may be carried forward)."""
    from dicontrol.config.impairments import concrete_links

    worst = max((resolve(rules, *c).max_delay_s for c in concrete_links(joints) if c[0] == link), default=0.0)
    return int(round(worst / dt))


def impaired_for(inner: Any, cfg: Any, receiver: str) -> Any:
    """``inner`` with the configuration's impairments on the links ``receiver`` receives, or ``inner`` itself."""
    from dicontrol.protocol.keys import Keys

    rules = cfg.impairment_rules
    if not rules:
        return inner
    keys = Keys(cfg.arm)
    unit = cfg.dt if cfg.mode == "lockstep" else None
    return ImpairedBus(inner, rules, cfg.seed, lambda key: keys.link_of(key, receiver), unit)


__all__ = ["ImpairedBus", "LinkImpairment", "impaired_for"]
