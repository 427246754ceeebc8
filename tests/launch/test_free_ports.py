"""The launcher's loopback ports: distinct, outside the kernel's ephemeral range; a part's port is its own."""

import os
import socket
import subprocess
import sys
import time

import pytest

from dicontrol.common.errors import BusTimeout, DicError
from dicontrol.launch import launcher
from dicontrol.launch.launcher import free_tcp_endpoint, free_tcp_endpoints, wait_for_tcp


def _port(endpoint: str) -> int:
    return int(endpoint.rsplit(":", 1)[1])


def test_ports_are_distinct_across_calls_and_outside_the_ephemeral_range():
    """Hundreds of ports handed out one by one and in groups: never the same twice, never ephemeral."""
    if not launcher._candidate_ports():
        pytest.skip(f"the ephemeral range {launcher._ephemeral_range()} leaves no port to draw from")
    ports = [_port(free_tcp_endpoint()) for _ in range(300)] + [_port(e) for e in free_tcp_endpoints(50)]
    assert len(set(ports)) == len(ports)
    low, high = launcher._ephemeral_range()
    assert all(p >= launcher.LOWEST_PORT and not low <= p <= high for p in ports), (min(ports), max(ports), low)


def test_the_draw_skips_the_ephemeral_range_wherever_it_lies(monkeypatch):
    """Ports are drawn only outside the ephemeral range, wherever it lies; with no room outside, the kernel chooses."""
    monkeypatch.setattr(launcher, "_ephemeral_range", lambda: (10500, 60999))
    assert launcher._candidate_ports() == [range(10000, 10500), range(61000, 65536)]
    drawn = {launcher._draw_port() for _ in range(2000)}
    assert drawn and all(10000 <= p < 10500 or 61000 <= p <= 65535 for p in drawn)
    monkeypatch.setattr(launcher, "_ephemeral_range", lambda: (1024, 65535))
    assert launcher._candidate_ports() == [] and launcher._draw_port() == 0  # the kernel's choice, warned about


def test_a_port_in_use_is_never_handed_out(monkeypatch):
    """The draw is steered onto a port something listens on: the launcher skips it."""
    real = launcher._draw_port
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        busy = taken.getsockname()[1]
        draws = iter([busy, busy, busy])
        monkeypatch.setattr(launcher, "_draw_port", lambda: next(draws, None) or real())
        got = [_port(e) for e in free_tcp_endpoints(3)]
    assert busy not in got and len(set(got)) == 3


def test_ipv6_endpoints_are_bracketed():
    """An IPv6 endpoint has its address in brackets and a port no lower than the launcher's lowest."""
    try:
        with socket.socket(socket.AF_INET6) as s:
            s.bind(("::1", 0))
    except OSError:
        pytest.skip("no IPv6 loopback here")
    (endpoint,) = free_tcp_endpoints(1, "::1")
    assert endpoint.startswith("tcp/[::1]:") and _port(endpoint) >= launcher.LOWEST_PORT


def test_wait_fails_at_once_when_the_process_exits_first():
    """A wait on a process that exits before listening fails at once, naming it and its exit code."""
    proc = subprocess.Popen([sys.executable, "-c", "import sys; sys.exit(3)"])
    start = time.monotonic()
    with pytest.raises(DicError, match=r"agent1 exited \(exit code 3\) instead of listening"):
        wait_for_tcp(free_tcp_endpoint(), timeout_s=30.0, proc=proc, what="agent1")
    assert time.monotonic() - start < 10.0


_LISTEN_LATER = """
import socket, sys, time
time.sleep(float(sys.argv[2]))
s = socket.socket()
s.bind(("127.0.0.1", int(sys.argv[1])))
s.listen()
time.sleep(30)
"""


def test_a_port_another_process_holds_does_not_count():
    """Something else listens on the port from the start; the wait ends only when the child itself listens
    (here it cannot, and exits), and a child that does listen, late, ends it."""
    if launcher._listens(os.getpid(), 1) is None:
        pytest.skip("/proc does not show sockets here")
    with socket.socket() as other:
        other.bind(("127.0.0.1", 0))
        other.listen()
        port = other.getsockname()[1]
        child = subprocess.Popen([sys.executable, "-c", _LISTEN_LATER, str(port), "0.5"], stderr=subprocess.DEVNULL)
        with pytest.raises(DicError, match=r"agent0 exited \(exit code 1\)"):  # its bind fails: EADDRINUSE
            wait_for_tcp(f"tcp/127.0.0.1:{port}", timeout_s=20.0, proc=child, what="agent0")
    (endpoint,) = free_tcp_endpoints(1)
    child = subprocess.Popen([sys.executable, "-c", _LISTEN_LATER, str(_port(endpoint)), "0.5"])
    try:
        assert launcher._listens(child.pid, _port(endpoint)) is False
        wait_for_tcp(endpoint, timeout_s=20.0, proc=child, what="agent0")
        assert launcher._listens(child.pid, _port(endpoint)) is True
    finally:
        child.kill()
        child.wait()


def test_a_listener_in_a_child_of_the_process_counts():
    """`dic up` does not listen itself: its router, a child, does; /proc shows the listener is in its tree."""
    if launcher._listens(os.getpid(), 1) is None:
        pytest.skip("/proc does not show sockets here: any listener would end the wait")
    (endpoint,) = free_tcp_endpoints(1)
    parent = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import subprocess, sys; subprocess.run([sys.executable, '-c', sys.argv[1], sys.argv[2], '0.2'])",
            _LISTEN_LATER,
            str(_port(endpoint)),
        ]
    )
    try:
        assert launcher._listens(parent.pid, _port(endpoint)) is False  # nothing yet
        wait_for_tcp(endpoint, timeout_s=20.0, proc=parent, what="dic up")
        assert launcher._listens(parent.pid, _port(endpoint)) is True  # its child's socket, in its tree
    finally:
        parent.kill()
        parent.wait()


def test_wait_times_out_naming_what_it_waited_for():
    """A wait that runs out of time fails naming what it waited for."""
    with pytest.raises(BusTimeout, match="the plant did not start listening"):
        wait_for_tcp(free_tcp_endpoint(), timeout_s=0.3, what="the plant")
