"""The launcher's loopback ports: distinct, outside the kernel's ephemeral range, and a dead part fails the wait."""

import random
import socket
import subprocess
import sys
import time

import pytest

from dic_common.errors import BusTimeout, DicError
from launching import launcher
from launching.launcher import free_tcp_endpoint, free_tcp_endpoints, wait_for_tcp


def _port(endpoint: str) -> int:
    return int(endpoint.rsplit(":", 1)[1])


def test_ports_are_distinct_across_calls_and_below_the_ephemeral_range():
    """Hundreds of ports handed out one by one and in groups: never the same twice, never ephemeral."""
    ports = [_port(free_tcp_endpoint()) for _ in range(300)] + [_port(e) for e in free_tcp_endpoints(50)]
    assert len(set(ports)) == len(ports)
    low = launcher._ephemeral_low()
    assert all(launcher.LOWEST_PORT <= p < low for p in ports), (min(ports), max(ports), low)


def test_a_port_in_use_is_never_handed_out(monkeypatch):
    """The draw is steered onto a port something listens on: the launcher skips it."""
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        busy = taken.getsockname()[1]
        draws = iter([busy, busy, busy])

        class Steered(random.Random):
            def randrange(self, *args, **kwargs):  # the busy port first, then whatever
                return next(draws, None) or super().randrange(*args, **kwargs)

        monkeypatch.setattr(launcher, "_draw", Steered())
        monkeypatch.setattr(launcher, "_ephemeral_low", lambda: 65535)  # the busy port is inside the range
        got = [_port(e) for e in free_tcp_endpoints(3)]
    assert busy not in got and len(set(got)) == 3


def test_wait_fails_at_once_when_the_process_exits_first():
    proc = subprocess.Popen([sys.executable, "-c", "import sys; sys.exit(3)"])
    start = time.monotonic()
    with pytest.raises(DicError, match=r"agent1 exited \(exit code 3\) instead of listening"):
        wait_for_tcp(free_tcp_endpoint(), timeout_s=30.0, proc=proc, what="agent1")
    assert time.monotonic() - start < 10.0


def test_wait_fails_when_another_process_holds_the_port():
    """The port answers, but the part meant to listen there is dead: someone else holds it."""
    with socket.socket() as other:
        other.bind(("127.0.0.1", 0))
        other.listen()
        endpoint = f"tcp/127.0.0.1:{other.getsockname()[1]}"
        proc = subprocess.Popen([sys.executable, "-c", "pass"])
        proc.wait()
        with pytest.raises(DicError, match="agent0 exited"):
            wait_for_tcp(endpoint, timeout_s=5.0, proc=proc, what="agent0")


def test_wait_times_out_naming_what_it_waited_for():
    with pytest.raises(BusTimeout, match="the plant did not start listening"):
        wait_for_tcp(free_tcp_endpoint(), timeout_s=0.3, what="the plant")
