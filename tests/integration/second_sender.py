"""A second plant and a second orchestrator, as a session of their own: echo the arm's sensing of one joint and
its gain rows for it, valid and in time, from another Zenoh session (for the tests of the sender lock)."""

import time

from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus
from dicontrol.protocol.keys import Keys


def echo_from_a_second_session(opts: BusOptions, arm: str, joint: int, seconds: float) -> dict[str, int]:
    """For ``seconds`` (wall), put again every sensing of ``joint`` and every gain row for it, from a session of
    its own opened with ``opts``; return how many of each were echoed."""
    keys = Keys(arm)
    bus = ZenohBus.open(opts, "second")
    echoed = {"sense": 0, "gains": 0}
    try:
        pubs = {"sense": bus.publisher(keys.sense(joint)), "gains": bus.publisher(keys.gains(joint))}

        own = str(bus.session.info.zid())

        def echo(kind):
            def handler(msg):
                if msg.source != own:  # not its own echo back
                    pubs[kind].put(msg.payload, msg.stamp)
                    echoed[kind] += 1

            return handler

        bus.subscribe(keys.sense(joint), echo("sense"))
        bus.subscribe(keys.gains(joint), echo("gains"))
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            bus.wait(0.05)
    finally:
        bus.close()
    return echoed
