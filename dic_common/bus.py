"""The bus seam: opening a Zenoh session, a thread-safe inbox, counted rejections.

Low-rate traffic (gain rows, peer angles, wrenches) arrives through Zenoh
callbacks, which run on Zenoh threads and must never block: they only put raw
payloads into an ``Inbox`` that the main thread drains. The per-step hot path
(sense, cmd) uses a Zenoh FIFO channel read with a blocking ``recv()`` in the
main thread instead, which measured about 1.5x faster here than a callback
handing over to the main thread (see docs/design.md).
"""

from __future__ import annotations

import json
import logging
import queue
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import zenoh

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"

log = logging.getLogger("dic.bus")


@dataclass(frozen=True)
class BusOptions:
    """How a process reaches the router.

    Attributes:
        connect: Endpoints to connect to, e.g. ``("tcp/127.0.0.1:7447",)``.
        listen: Endpoints to listen on (the router listens; clients usually not).
        mode: Zenoh mode: ``"client"`` for parts, ``"router"`` for ``dic router``.
        low_latency: Zenoh's low-latency transport (every participant must agree).
    """

    connect: tuple[str, ...] = (DEFAULT_ENDPOINT,)
    listen: tuple[str, ...] = ()
    mode: str = "client"
    low_latency: bool = True


def zenoh_config(opts: BusOptions) -> zenoh.Config:
    """Build the Zenoh configuration; multicast scouting is always off."""
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(opts.mode))
    conf.insert_json5("connect/endpoints", json.dumps(list(opts.connect)))
    conf.insert_json5("listen/endpoints", json.dumps(list(opts.listen)))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    if opts.low_latency:
        conf.insert_json5("transport/unicast/lowlatency", "true")
        conf.insert_json5("transport/unicast/qos/enabled", "false")
    return conf


def open_session(opts: BusOptions) -> zenoh.Session:
    """Open a Zenoh session; raise with advice if the router cannot be reached."""
    try:
        return zenoh.open(zenoh_config(opts))
    except zenoh.ZError as exc:
        raise ConnectionError(
            f"cannot open a Zenoh {opts.mode} session (connect={list(opts.connect)}, "
            f"listen={list(opts.listen)}): {exc}. Is `dic router` running there?"
        ) from exc


class Inbox:
    """A FIFO of (tag, payload) filled by Zenoh callbacks, drained by the main thread."""

    def __init__(self) -> None:
        self._q: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()

    def callback(self, tag: str) -> Callable[[zenoh.Sample], None]:
        """A non-blocking Zenoh callback that files each sample under ``tag``."""
        put = self._q.put

        def on_sample(sample: zenoh.Sample) -> None:
            put((tag, sample.payload.to_bytes()))

        return on_sample

    def put(self, tag: str, payload: bytes) -> None:
        self._q.put((tag, payload))

    def drain(self) -> list[tuple[str, bytes]]:
        """Everything queued right now, without blocking."""
        items = []
        q = self._q
        while not q.empty():
            items.append(q.get_nowait())
        return items

    def get(self, timeout_s: float) -> tuple[str, bytes] | None:
        """Next item, or None after ``timeout_s`` seconds."""
        try:
            return self._q.get(timeout=timeout_s)
        except queue.Empty:
            return None


@dataclass
class Rejections:
    """Counts rejected messages per key and logs the reason (rate-limited per key)."""

    part: str
    counts: Counter[str] = field(default_factory=Counter)
    last_reason: dict[str, str] = field(default_factory=dict)
    _last_log: dict[str, float] = field(default_factory=dict)

    def reject(self, key: str, reason: str) -> None:
        self.counts[key] += 1
        self.last_reason[key] = reason
        now = time.monotonic()
        if now - self._last_log.get(key, -1e9) > 1.0:
            self._last_log[key] = now
            log.warning("%s rejected a message on %s (%d so far): %s",
                        self.part, key, self.counts[key], reason)

    def reject_error(self, key: str, exc: Exception) -> None:
        """Count a message whose decoding or check raised ``exc``: its reason, or the unexpected error."""
        from dic_common.errors import DicError

        self.reject(key, str(exc) if isinstance(exc, DicError) else f"unexpected {type(exc).__name__}: {exc}")

    def snapshot(self) -> dict[str, Any]:
        return {"part": self.part, "rejected": dict(self.counts), "last_reason": dict(self.last_reason)}


def serve_stats(session: zenoh.Session, key: str, snapshot: Callable[[], dict[str, Any]]) -> Any:
    """Declare a queryable answering ``snapshot()`` as msgpack on ``key``."""
    from dic_common.wire import encode_map

    def on_query(query: zenoh.Query) -> None:
        query.reply(key, encode_map(snapshot()))

    return session.declare_queryable(key, on_query)


def query_one(session: zenoh.Session, key: str, timeout_s: float, payload: bytes | None = None) -> bytes | None:
    """Send one query and return the first reply's payload, or None if none came in time."""
    replies = session.get(key, payload=payload, timeout=timeout_s)
    for reply in replies:
        if reply.ok is not None:
            return reply.ok.payload.to_bytes()
    return None


def query_all(session: zenoh.Session, key: str, timeout_s: float) -> list[bytes]:
    """Send one query and return every reply's payload received within ``timeout_s``."""
    # No consolidation: several replies on one key are all wanted (Zenoh keeps only the latest by default).
    replies = session.get(key, timeout=timeout_s, consolidation=zenoh.ConsolidationMode.NONE)
    return [r.ok.payload.to_bytes() for r in replies if r.ok is not None]


def setup_logging(part: str, level: str = "INFO") -> None:
    """One log format for every process: time, part, level, message."""
    logging.basicConfig(level=level, format=f"%(asctime)s {part} %(levelname)s %(message)s")
