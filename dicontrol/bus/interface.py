"""What every process may do on the bus, and nothing else.

A part (plant, agent, orchestrator, client) is handed a ``Bus``; it never
declares a Zenoh object itself. Messages reach a part's handlers only on the
thread that calls ``poll``/``wait``/``wait_hot`` (its driver), never on a
transport thread, so parts need no locks for their own state.

Stamps: a publisher may stamp a message with the sender's control step
(an int). Lockstep drivers and the impairment layer use stamps to know which
step a message belongs to without decoding it; ``passed(key)`` is the largest
stamp that has gone through the receiving side of a key (delivered, or held
or dropped by an impairment), which is what a lockstep wait needs to know.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from dicontrol.protocol.wire import MAX_STEP


@dataclass(frozen=True, slots=True)
class Message:
    """One received message: its exact key, raw payload and the sender's step stamp (or None).

    ``stamp_error``: why the sender's stamp could not be read (an attachment that is not 8 bytes,
    or beyond the largest step); ``stamp`` is then None and the part refuses the message
    (``Rejections.bad_stamp``), never taking it for an unstamped one.

    ``source``: the sending session's id as the transport gives it (Zenoh's session id, which every bus of
    ours sets on its puts and Zenoh on its replies), or None for a sender that names none. It tells two
    sessions apart (a second plant from the first); it is not proof of who sent: a sender may name any id.
    The transport hands over what it has (``sender``: a session id, or Zenoh's source info), read into a
    string only by a handler that asks (a cost on the hot path).
    """

    key: str
    payload: bytes
    stamp: int | None = None
    stamp_error: str | None = None
    sender: Any = None

    @property
    def source(self) -> str | None:
        """The sending session's id, or None where the sender names none."""
        s = self.sender
        if s is None or isinstance(s, str):
            return s
        return str(getattr(getattr(s, "source_id", s), "zid", s))  # Zenoh's SourceInfo, or a replier's id


def received(key: str, payload: bytes, attachment: bytes | None, source: Any = None) -> Message:
    """A received message from its transport's attachment: the sender's step stamp, or why it is not one.

    A stamp is 8 bytes, little-endian, below MAX_STEP (docs/wire.md, Stamps).
    """
    if attachment is None:
        return Message(key, payload, sender=source)
    if len(attachment) != 8:
        return Message(key, payload, None, f"a step stamp must be 8 bytes, got {len(attachment)}", source)
    stamp = int.from_bytes(attachment, "little")
    if stamp >= MAX_STEP:
        return Message(key, payload, None, f"step stamp {stamp} is beyond the largest step {MAX_STEP - 1}", source)
    return Message(key, payload, stamp, sender=source)


Handler = Callable[[Message], "bool | None"]
"""Takes one message; returning False says it was rejected (its stamp then does not count as passed)."""
AliveHandler = Callable[[str, bool, float], None]
"""Told a liveliness token's key, whether it has just appeared (True) or vanished (False), and when the
transport heard of it [s, time.monotonic()]: a driver blocked on its hot key hears of it only when it wakes."""
QueryHandler = Callable[[str, bytes], list[tuple[str, bytes]]]
"""Answers a query on the queryable's own key (key, query payload) with (key, payload) replies.

Runs on a transport thread and must not block."""


class Declaration(Protocol):
    def undeclare(self) -> None: ...


class Publisher(Protocol):
    def put(self, payload: bytes, stamp: int | None = None) -> None: ...

    def undeclare(self) -> None: ...


class Bus(Protocol):
    """The seam. Implementations: ZenohBus, MemoryBus; layers: ImpairedBus."""

    name: str

    def publisher(self, key: str) -> Publisher:
        """A publisher on one exact key."""
        ...

    def subscribe(self, key_expr: str, handler: Handler, hot: bool = False) -> Declaration:
        """Call ``handler`` for each message on ``key_expr``, from the driver's thread.

        ``hot`` marks the one per-step key a driver blocks on with ``wait_hot``
        (the fastest path the transport has); at most one per bus.
        """
        ...

    def serve(self, key: str, handler: QueryHandler, reads_payload: bool = True) -> Declaration:
        """Answer queries on ``key``; ``reads_payload=False``: the handler is given b"" and a query's payload is
        never copied out of the transport (a queryable that ignores it cannot be made to hold a large one)."""
        ...

    def query(self, key_expr: str, payload: bytes | None = None, timeout_s: float = 1.0) -> list[Message]:
        """Every reply received within ``timeout_s``, in arrival order."""
        ...

    def declare_token(self, key: str) -> Declaration:
        """A liveliness token: others see ``key`` alive until it is undeclared or the process dies."""
        ...

    def alive(self, key_expr: str, timeout_s: float = 1.0) -> set[str]:
        """The keys of the liveliness tokens alive now that match ``key_expr``."""
        ...

    def watch_alive(self, key_expr: str, on_change: AliveHandler) -> Declaration:
        """Call ``on_change(key, alive, heard_at)`` from the driver's thread as tokens matching ``key_expr`` appear
        (True) and vanish (False: undeclared, or its process died); tokens already there are reported first."""
        ...

    def poll(self) -> int:
        """Deliver every message already received, without blocking; return how many."""
        ...

    def wait(self, timeout_s: float) -> int:
        """Block until at least one (non-hot) message is delivered or ``timeout_s`` passes; return how many."""
        ...

    def wait_hot(self) -> None:
        """Block until the hot subscription receives a message; deliver it and everything else queued."""
        ...

    def passed(self, key: str) -> int | None:
        """The largest stamp received on the exact ``key`` so far (None: nothing stamped yet)."""
        ...

    def advance_to_step(self, k: int) -> None:
        """Lockstep: tell time-dependent layers the receiver's control step ``k`` (what is due by then is delivered)."""
        ...

    def advance_to_time(self, t_s: float) -> None:
        """Real time: tell time-dependent layers the receiver's clock, ``time.monotonic()`` [s]."""
        ...

    def counters(self) -> dict[str, dict[str, int]]:
        """Per-link counts (delivered, dropped, late, duplicated) of layers that keep them; {} otherwise."""
        ...

    def close(self) -> None: ...
