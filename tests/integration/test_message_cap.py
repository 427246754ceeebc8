"""The router drops a message larger than MAX_MESSAGE_BYTES while it receives it: a 100 MB put or query reaches no
one and the router does not hold it; what is small still passes."""

import subprocess
import sys
import time

import pytest

from dicontrol.bus.zenoh_bus import MAX_MESSAGE_BYTES, BusOptions, ZenohBus
from dicontrol.launch.launcher import free_tcp_endpoint, wait_for_tcp

pytestmark = pytest.mark.integration
BIG = 100_000_000


def _rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as fh:
        return next(int(line.split()[1]) / 1024 for line in fh if line.startswith("VmRSS"))


def test_a_100_mb_put_and_query_reach_no_one_and_the_router_holds_neither():
    """`dic router`, a subscriber and a queryable that reads its payloads, and a sender on Zenoh's default transport
    (a link that fragments): the big put and query are dropped at the router, which grows by much less than
    they weigh; a small put and query before and after pass."""
    assert MAX_MESSAGE_BYTES < BIG / 10
    endpoint = free_tcp_endpoint()
    router = subprocess.Popen([sys.executable, "-m", "dicontrol.cli.main", "router", "--listen", endpoint])
    rx = tx = None
    try:
        wait_for_tcp(endpoint, timeout_s=15.0, proc=router)
        got: list[int] = []
        asked: list[int] = []
        rx = ZenohBus.open(BusOptions(connect=(endpoint,)), "receiver")
        rx.subscribe("test/**", lambda msg: got.append(len(msg.payload)))
        rx.serve("test/q", lambda key, payload: (asked.append(len(payload)), [(key, b"ok")])[1])
        tx = ZenohBus.open(BusOptions(connect=(endpoint,), low_latency=False), "sender")
        pub = tx.publisher("test/put")
        time.sleep(0.5)
        before = _rss_mb(router.pid)
        for size in (1000, BIG, 2000):
            pub.put(b"x" * size)
            replies = tx.query("test/q", payload=b"y" * size, timeout_s=5.0)
            time.sleep(1.0 if size == BIG else 0.3)
            rx.poll()
            assert (size in got, size in asked, len(replies)) == ((True, True, 1) if size < BIG else (False, False, 0))
        assert _rss_mb(router.pid) - before < 0.2 * BIG / 1e6, (before, _rss_mb(router.pid))
    finally:
        for bus in (rx, tx):
            if bus is not None:
                bus.close()
        router.terminate()
        router.wait(timeout=10)
