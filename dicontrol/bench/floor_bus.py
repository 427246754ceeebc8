"""What the bare floors share (dicontrol/bench/floor.py, peer_floor.py): a part's bus as the parts open theirs,
and the first round that waits until every process of the loop answers."""

from __future__ import annotations

import time
from typing import Any

from dicontrol.common.errors import DicError

START_TIMEOUT_S = 60.0  # how long the processes of a floor may take to connect and answer their first message [s]


def floor_bus(name: str, connect: tuple[str, ...], listen: tuple[str, ...]) -> Any:
    """A Zenoh peer's bus with the parts' scheduling and one Zenoh worker thread, as every part opens its own."""
    from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus, use_one_worker_thread
    from dicontrol.runtime.scheduling import apply_scheduling

    apply_scheduling(name, None, None)
    use_one_worker_thread()
    return ZenohBus.open(BusOptions(connect=connect, listen=listen, mode="peer"), name)


def missing(bus: Any, keys: list[str], k: int) -> list[int]:
    """The indices of ``keys`` on which ``bus`` has not yet passed a message stamped ``k`` or later."""
    return [i for i, key in enumerate(keys) if (p := bus.passed(key)) is None or p < k]


def first_round(bus: Any, pubs: list[Any], keys: list[str], what: str) -> None:
    """Put step 0 on every publisher of ``pubs``, again every 0.1 s, until ``keys`` have all answered it; DicError
    naming the ``what`` that did not within START_TIMEOUT_S."""
    deadline = time.monotonic() + START_TIMEOUT_S
    while missing(bus, keys, 0):
        if time.monotonic() > deadline:
            raise DicError(f"{what} {missing(bus, keys, 0)} did not answer within {START_TIMEOUT_S:g} s")
        for pub in pubs:
            pub.put(b"", stamp=0)
        time.sleep(0.1)
        bus.poll()
