"""The in-memory bus: every part of a system in one process, messages delivered in order on ``pump``.

Publishing appends to each matching subscriber's queue; nothing is delivered
until the receiving bus is polled, so an in-process run is deterministic and
driven entirely by its driver (``MemoryNetwork.pump`` delivers until quiet).
Blocking waits make no sense in one thread: a wait with nothing queued means
the system is stuck, and raises.
"""

from __future__ import annotations

import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field

from dicontrol.bus.interface import AliveHandler, Handler, Message, QueryHandler, received
from dicontrol.bus.key_match import key_matches
from dicontrol.bus.watermark import Watermarks
from dicontrol.common.errors import DicError


class InProcessStall(DicError, RuntimeError):
    """A part waited on the in-memory bus with nothing queued: no other part can ever send it anything."""


@dataclass
class _Sub:
    bus: MemoryBus
    key_expr: str
    handler: Handler
    active: bool = True

    def undeclare(self) -> None:
        self.active = False
        self.bus.network._forget(self)


@dataclass
class _Decl:
    undo: Callable[[], None]

    def undeclare(self) -> None:
        self.undo()


@dataclass
class _Watch:
    bus: MemoryBus
    key_expr: str
    on_change: AliveHandler

    def tell(self, key: str, alive: bool) -> None:
        """Queued like a message: the watcher hears of it when its driver polls."""
        if key_matches(self.key_expr, key):
            heard = time.monotonic()
            self.bus.queue.append((lambda msg: self.on_change(msg.key, alive, heard), Message(key, b"")))

    def undeclare(self) -> None:
        if self in self.bus.network.watchers:
            self.bus.network.watchers.remove(self)


@dataclass
class _Pub:
    network: MemoryNetwork
    key: str
    source: str | None = None  # the publishing bus's session id (Message.source)

    def put(self, payload: bytes, stamp: int | None = None) -> None:
        self.network.deliver(Message(self.key, payload, stamp, sender=self.source))

    def undeclare(self) -> None:
        pass


@dataclass
class MemoryNetwork:
    """The shared medium of the buses of one process."""

    subs: list[_Sub] = field(default_factory=list)
    queryables: dict[str, tuple[QueryHandler, str]] = field(default_factory=dict)  # key: (handler, its source)
    tokens: Counter[str] = field(default_factory=Counter)
    watchers: list[_Watch] = field(default_factory=list)
    buses: list[MemoryBus] = field(default_factory=list)
    _routes: dict[str, list[_Sub]] = field(default_factory=dict)

    def bus(self, name: str) -> MemoryBus:
        b = MemoryBus(self, name)
        self.buses.append(b)
        return b

    def publish(self, key: str, payload: bytes, stamp: int | None) -> None:
        """Publish as a sender that names no session (Message.source None)."""
        self.deliver(Message(key, payload, stamp))

    def publish_attachment(self, key: str, payload: bytes, attachment: bytes | None) -> None:
        """Publish as a foreign Zenoh client could: any attachment bytes, read as a transport reads them."""
        self.deliver(received(key, payload, attachment))

    def deliver(self, msg: Message) -> None:
        route = self._routes.get(msg.key)
        if route is None:
            route = self._routes[msg.key] = [s for s in self.subs if key_matches(s.key_expr, msg.key)]
        for sub in route:
            sub.bus.queue.append((sub.handler, msg))

    def _add(self, sub: _Sub) -> None:
        self.subs.append(sub)
        self._routes.clear()

    def _forget(self, sub: _Sub) -> None:
        if sub in self.subs:
            self.subs.remove(sub)
        self._routes.clear()

    def pump(self, max_rounds: int = 10_000) -> int:
        """Deliver on every bus until no message is left; return how many were delivered."""
        total = 0
        buses = self.buses
        for _ in range(max_rounds):
            n = 0
            for b in buses:  # in order, each drained in turn; an empty queue is passed over without a call
                if b.queue:
                    n += b.poll()
            total += n
            if n == 0:
                return total
        raise InProcessStall(f"messages still flowing after {max_rounds} rounds: a feedback loop between parts")


class MemoryBus(Watermarks):
    """One part's view of a MemoryNetwork."""

    def __init__(self, network: MemoryNetwork, name: str) -> None:
        super().__init__()
        self.network, self.name = network, name
        self.source = f"memory:{name}:{len(network.buses)}"  # a session id of its own, as Zenoh gives each session
        self.queue: deque[tuple[Handler, Message]] = deque()

    def publisher(self, key: str) -> _Pub:
        return _Pub(self.network, key, self.source)

    def subscribe(self, key_expr: str, handler: Handler, hot: bool = False) -> _Sub:
        sub = _Sub(self, key_expr, handler)
        self.network._add(sub)
        return sub

    def serve(self, key: str, handler: QueryHandler, reads_payload: bool = True) -> _Decl:
        if not reads_payload:
            handler = _ignoring_payload(handler)
        self.network.queryables[key] = (handler, self.source)
        return _Decl(lambda: self.network.queryables.pop(key, None))  # type: ignore[arg-type,return-value]

    def query(self, key_expr: str, payload: bytes | None = None, timeout_s: float = 1.0) -> list[Message]:
        replies: list[Message] = []
        for key, (handler, source) in list(self.network.queryables.items()):
            if key_matches(key_expr, key) or key_matches(key, key_expr):
                replies.extend(Message(k, p, sender=source) for k, p in handler(key, payload or b""))
        return replies

    def declare_token(self, key: str) -> _Decl:
        net = self.network
        net.tokens[key] += 1
        if net.tokens[key] == 1:
            for w in list(net.watchers):
                w.tell(key, True)
        done = False

        def undo() -> None:
            nonlocal done
            if done:
                return
            done = True
            net.tokens[key] -= 1
            if net.tokens[key] <= 0:
                del net.tokens[key]
                for w in list(net.watchers):
                    w.tell(key, False)

        return _Decl(undo)

    def alive(self, key_expr: str, timeout_s: float = 1.0) -> set[str]:
        return {k for k in self.network.tokens if key_matches(key_expr, k)}

    def watch_alive(self, key_expr: str, on_change: AliveHandler) -> _Watch:
        watch = _Watch(self, key_expr, on_change)
        for key in sorted(self.network.tokens):
            watch.tell(key, True)
        self.network.watchers.append(watch)
        return watch

    def poll(self) -> int:
        n = 0
        q = self.queue
        while q:
            self._deliver(*q.popleft())
            n += 1
        return n

    def wait(self, timeout_s: float) -> int:
        n = self.poll()
        if n == 0:
            raise InProcessStall(f"{self.name} waits for a message that no part of this process will send")
        return n

    def wait_hot(self) -> None:
        self.wait(0.0)

    def close(self) -> None:
        self.queue.clear()


def _ignoring_payload(handler: QueryHandler) -> QueryHandler:
    """``handler`` given b"" for every query's payload (Bus.serve's ``reads_payload=False``)."""
    return lambda key, payload: handler(key, b"")
