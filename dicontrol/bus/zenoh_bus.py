"""The bus over Eclipse Zenoh.

Zenoh callbacks run on Zenoh threads and must never block: they only put
(handler, message) pairs into one queue that the part's driver drains
(``poll``/``wait``). The one hot key of a part (sense for an agent, cmd for
the plant) uses a Zenoh FIFO channel read with a blocking ``recv()`` in the
driver's thread instead, which measured about 1.5x faster here than a
callback hand-over (docs/design.md). Stamps travel as an 8-byte attachment.
"""

from __future__ import annotations

import json
import logging
import os
import queue
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from dicontrol.bus.interface import AliveHandler, Handler, Message, QueryHandler, received
from dicontrol.bus.watermark import Watermarks
from dicontrol.config.command_defaults import ROUTER_PORT

DEFAULT_ENDPOINT = f"tcp/127.0.0.1:{ROUTER_PORT}"
# One Tokio worker thread for all of Zenoh's runtimes (rx, tx, acceptor, net, app) in a hot-path part.
# Zenoh's default is two workers per runtime; with a plant and seven agents on two cores every extra
# thread that wakes costs a context switch. One worker measured 1.10x (planar3r) and 1.06x (panda) the
# lockstep rate and about half (planar3r) of the late commands in real time, in alternating runs
# (docs/design.md "Where a step's time goes").
ONE_WORKER_RUNTIME = (
    "(app:(worker_threads:1),acc:(handover:app),tx:(handover:app),rx:(handover:app),net:(handover:app))"
)
MODES = ("client", "peer", "router")
RECONNECT = {"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 2}
# Every session of ours, the router first, drops a message larger than this while it receives it (Zenoh's
# transport/link/rx/max_message_size), holding no more of it than this [bytes]: four times the largest message a
# part sends (an arm's files served with its configuration, dicontrol.model.arm_file.MAX_SERVED_BYTES). It acts
# where a message is received; on a sender it does nothing.
MAX_MESSAGE_BYTES = 4 * 1024 * 1024
MESSAGE_CAP = {"transport/link/rx/max_message_size": MAX_MESSAGE_BYTES}

log = logging.getLogger("dic.bus")


@dataclass(frozen=True)
class BusOptions:
    """How a process reaches the others.

    Attributes:
        connect: Endpoints to connect to, e.g. ``("tcp/127.0.0.1:7447",)``.
        listen: Endpoints to listen on (the router listens; clients usually not).
        mode: Zenoh mode: ``"client"`` for parts, ``"peer"`` for direct links, ``"router"``.
        low_latency: Zenoh's low-latency transport (every participant must agree).
        config_file: A standard Zenoh configuration file (JSON5) to start from; the
            flags above are applied on top of it only where given explicitly.
    """

    connect: tuple[str, ...] = (DEFAULT_ENDPOINT,)
    listen: tuple[str, ...] = ()
    mode: str = "client"
    low_latency: bool = True
    config_file: Path | None = None


def zenoh_config(opts: BusOptions) -> zenoh.Config:
    """The Zenoh configuration: the file if given (else fast reconnection), then mode, endpoints, no scouting,
    low latency, and the message size cap (MAX_MESSAGE_BYTES)."""
    if opts.mode not in MODES:
        raise ValueError(f"Zenoh mode {opts.mode!r} is not one of {', '.join(MODES)}")
    if opts.config_file is not None:
        try:
            conf = zenoh.Config.from_file(str(opts.config_file))
        except (zenoh.ZError, OSError) as exc:
            from dicontrol.common.errors import ConfigError

            raise ConfigError(f"cannot read the Zenoh configuration {opts.config_file}: {exc}") from None
    else:
        conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(opts.mode))
    if opts.connect or opts.config_file is None:
        conf.insert_json5("connect/endpoints", json.dumps(list(opts.connect)))
    if opts.listen or opts.config_file is None:
        conf.insert_json5("listen/endpoints", json.dumps(list(opts.listen)))
    if opts.config_file is None:
        # A lost router or peer is tried again every 0.1 s, backing off to 0.5 s (Zenoh's defaults go up
        # to 4 s: seconds without gain rows after a router comes back).
        conf.insert_json5("connect/retry", json.dumps(RECONNECT))
    for key, value in MESSAGE_CAP.items():  # on top of a configuration file too: every session of ours caps
        conf.insert_json5(key, json.dumps(value))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "false")
    if opts.low_latency:
        conf.insert_json5("transport/unicast/lowlatency", "true")
        conf.insert_json5("transport/unicast/qos/enabled", "false")
    return conf


def use_one_worker_thread() -> str:
    """Ask Zenoh for one worker thread in this process unless ZENOH_RUNTIME is set; return what is in force.

    ``DIC_ZENOH_RUNTIME=zenoh-default`` keeps Zenoh's own default (for comparisons). Call
    before the first session opens: Zenoh reads the variable once, when its runtime starts.
    """
    if os.environ.get("DIC_ZENOH_RUNTIME") == "zenoh-default":
        return os.environ.get("ZENOH_RUNTIME", "zenoh default")
    return os.environ.setdefault("ZENOH_RUNTIME", ONE_WORKER_RUNTIME)


def open_session(opts: BusOptions) -> zenoh.Session:
    """Open a Zenoh session; raise ConnectionError with advice if it cannot be opened."""
    try:
        return zenoh.open(zenoh_config(opts))
    except zenoh.ZError as exc:
        raise ConnectionError(
            f"cannot open a Zenoh {opts.mode} session (connect={list(opts.connect)}, "
            f"listen={list(opts.listen)}): {exc}. Is `dic router` running there?"
        ) from exc


def _message(sample: zenoh.Sample) -> Message:
    att = sample.attachment
    return received(
        str(sample.key_expr), sample.payload.to_bytes(), None if att is None else att.to_bytes(), sample.source_info
    )


class _Pub:
    """A publisher whose every sample names its session (Zenoh's source info: the session id, receivers' Message
    ``source``)."""

    def __init__(self, session: zenoh.Session, key: str) -> None:
        self._pub = session.declare_publisher(key, express=True, congestion_control=zenoh.CongestionControl.BLOCK)
        self._put = self._pub.put
        self._source = zenoh.SourceInfo(self._pub.id, 0)

    def put(self, payload: bytes, stamp: int | None = None) -> None:
        if stamp is None:
            self._put(payload, source_info=self._source)
        else:
            self._put(payload, attachment=stamp.to_bytes(8, "little"), source_info=self._source)

    def undeclare(self) -> None:
        self._pub.undeclare()


class ZenohBus(Watermarks):
    """A part's bus on a Zenoh session (which it owns and closes)."""

    def __init__(self, session: zenoh.Session, name: str) -> None:
        super().__init__()
        self.session, self.name = session, name
        self._inbox: queue.SimpleQueue[tuple[Handler, Message]] = queue.SimpleQueue()
        self._hot: Any = None
        self._hot_handler: Handler | None = None
        self._decls: list[Any] = []

    @classmethod
    def open(cls, opts: BusOptions, name: str) -> ZenohBus:
        return cls(open_session(opts), name)

    def publisher(self, key: str) -> _Pub:
        return _Pub(self.session, key)

    def subscribe(self, key_expr: str, handler: Handler, hot: bool = False) -> Any:
        if hot:
            if self._hot is not None:
                raise RuntimeError(f"{self.name} already has a hot subscription")
            self._hot = self.session.declare_subscriber(key_expr, zenoh.handlers.FifoChannel(4096))
            self._hot_handler = handler
            return self._hot
        put = self._inbox.put

        def on_sample(sample: zenoh.Sample) -> None:
            put((handler, _message(sample)))

        return self.session.declare_subscriber(key_expr, on_sample)

    def serve(self, key: str, handler: QueryHandler, reads_payload: bool = True) -> Any:
        def on_query(query: zenoh.Query) -> None:
            payload = query.payload.to_bytes() if reads_payload and query.payload is not None else b""
            try:
                replies = handler(key, payload)
            except Exception:  # a queryable must answer nothing rather than kill a Zenoh thread
                log.exception("%s: queryable %s failed", self.name, key)
                return
            for k, p in replies:
                query.reply(k, p)

        return self.session.declare_queryable(key, on_query)

    def query(self, key_expr: str, payload: bytes | None = None, timeout_s: float = 1.0) -> list[Message]:
        # No consolidation: several replies on one key are all wanted (Zenoh keeps only the latest by default).
        replies = self.session.get(
            key_expr, payload=payload, timeout=timeout_s, consolidation=zenoh.ConsolidationMode.NONE
        )
        return [
            Message(
                str(r.ok.key_expr),
                r.ok.payload.to_bytes(),
                sender=r.replier_id,  # the replying session's id
            )
            for r in replies
            if r.ok is not None
        ]

    def declare_token(self, key: str) -> Any:
        return self.session.liveliness().declare_token(key)

    def alive(self, key_expr: str, timeout_s: float = 1.0) -> set[str]:
        return {
            str(r.ok.key_expr) for r in self.session.liveliness().get(key_expr, timeout=timeout_s) if r.ok is not None
        }

    def watch_alive(self, key_expr: str, on_change: AliveHandler) -> Any:
        put = self._inbox.put

        def on_sample(sample: zenoh.Sample) -> None:  # a Zenoh thread: note the time, hand it to the driver
            alive, heard = sample.kind == zenoh.SampleKind.PUT, time.monotonic()
            put((lambda msg: on_change(msg.key, alive, heard), Message(str(sample.key_expr), b"")))

        return self.session.liveliness().declare_subscriber(key_expr, on_sample, history=True)

    def poll(self) -> int:
        n = 0
        inbox = self._inbox
        while not inbox.empty():
            self._deliver(*inbox.get_nowait())
            n += 1
        if self._hot is not None:
            assert self._hot_handler is not None
            while (sample := self._hot.try_recv()) is not None:
                self._deliver(self._hot_handler, _message(sample))
                n += 1
        return n

    def wait(self, timeout_s: float) -> int:
        try:
            item = self._inbox.get(timeout=timeout_s)
        except queue.Empty:
            return 0
        self._deliver(*item)
        n = 1
        inbox = self._inbox
        while not inbox.empty():
            self._deliver(*inbox.get_nowait())
            n += 1
        return n

    def wait_hot(self) -> None:
        if self._hot is None:
            raise RuntimeError(f"{self.name} has no hot subscription to wait on")
        sample = self._hot.recv()
        inbox = self._inbox
        while not inbox.empty():
            self._deliver(*inbox.get_nowait())
        assert self._hot_handler is not None
        self._deliver(self._hot_handler, _message(sample))

    def close(self) -> None:
        """Undeclaring happens with the session: Zenoh undeclares what a closed session declared."""
        self.session.close()
