"""What a bus without layers does for the driver-side calls: stamps seen, no clock, no link counts."""

from __future__ import annotations

from dicontrol.bus.interface import Handler, Message


class Watermarks:
    """Keeps ``passed(key)``: the largest stamp delivered per exact key (a transport delivers in order).

    A handler that returns False has rejected the message: its stamp does not count, so a bogus
    message cannot move a lockstep clock.
    """

    def __init__(self) -> None:
        self._passed: dict[str, int] = {}

    def _deliver(self, handler: Handler, msg: Message) -> None:
        accepted = handler(msg)
        if accepted is not False and msg.stamp is not None and msg.stamp > self._passed.get(msg.key, -1):
            self._passed[msg.key] = msg.stamp

    def passed(self, key: str) -> int | None:
        return self._passed.get(key)

    def advance_to_step(self, k: int) -> None:
        """No layer here keeps time."""

    def advance_to_time(self, t_s: float) -> None:
        """No layer here keeps time."""

    def counters(self) -> dict[str, dict[str, int]]:
        return {}
