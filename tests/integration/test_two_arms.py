"""Two arms on one router: `dic up --connect` joins a router already running instead of starting its own; each
arm runs with its own parts, under its own keys, and neither reads or refuses anything of the other's."""

import json
import signal
import subprocess
import sys
import time

import pytest

from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus
from dicontrol.launch.launcher import free_tcp_endpoint, wait_for_tcp
from dicontrol.protocol.keys import Keys

pytestmark = pytest.mark.integration


def _up(endpoint, arm, stiffness, stats, log):
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "up",
            "--connect",
            endpoint,
            "--arm",
            arm,
            "--robot",
            "planar2r",
            "--stiffness",
            stiffness,
            "--duration",
            "1.5",
            "--stats-json",
            str(stats),
        ],
        stdout=log.open("w"),
        stderr=subprocess.STDOUT,
    )


def test_two_arms_run_side_by_side_on_one_router_each_under_its_own_keys(tmp_path):
    """`dic router`, then two `dic up --connect` (arms left and right, other stiffnesses, lockstep, 1.5 s): both end
    with exit 0 and every step; each orchestrator distributes its own arm's stiffness; no part refused a message
    (a part reading the other arm's keys would refuse its rows of another size or its stamps); the router is still
    up afterwards (neither `dic up` stopped it)."""
    endpoint = free_tcp_endpoint()
    router = subprocess.Popen(
        [sys.executable, "-m", "dicontrol.cli.main", "router", "--listen", endpoint],
        stdout=(tmp_path / "router.log").open("w"),
        stderr=subprocess.STDOUT,
    )
    try:
        wait_for_tcp(endpoint, 15.0, router)
        arms = {"left": "300,200", "right": "500,250"}
        ups = {arm: _up(endpoint, arm, k, tmp_path / f"{arm}.json", tmp_path / f"{arm}.log") for arm, k in arms.items()}
        for arm, up in ups.items():
            assert up.wait(timeout=180) == 0, (tmp_path / f"{arm}.log").read_text()[-3000:]
        for arm, stiffness in arms.items():
            stats = json.loads((tmp_path / f"{arm}.json").read_text())
            assert set(stats) >= {"plant", "orchestrator", "agent0", "agent1", "up"}
            assert stats["plant"]["steps"] == 1500
            assert stats["orchestrator"]["desired"]["stiffness"] == [float(v) for v in stiffness.split(",")]
            assert all(not s.get("rejected") for part, s in stats.items() if part != "up"), arm
        assert router.poll() is None  # still up: the router is not theirs to stop
    finally:
        router.terminate()
        router.wait(timeout=10)


def test_joining_where_no_router_runs_is_refused_at_once(tmp_path):
    """`dic up --connect` an endpoint where nothing listens: exit 2 within seconds, saying how to start one; one
    without its protocol: exit 2 saying the form."""
    endpoint = free_tcp_endpoint()
    res = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "up", "--connect", endpoint, "--robot", "planar2r"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2 and "no router accepts connections there" in res.stderr, res.stderr[-2000:]
    bare = subprocess.run(  # no protocol: refused with the form, not a traceback
        [sys.executable, "-m", "dicontrol.cli.main", "up", "--connect", "127.0.0.1:7447", "--robot", "planar2r"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bare.returncode == 2 and "an endpoint is PROTOCOL/HOST:PORT" in bare.stderr, bare.stderr[-2000:]


def test_a_second_up_of_an_arm_already_on_the_router_is_refused_before_it_starts_anything(tmp_path):
    """`dic up --connect --arm left` while arm left runs there: exit 2 naming the arm, and the running arm's parts are
    the only ones (no second set of agents joins it); it runs on and stops cleanly."""
    endpoint = free_tcp_endpoint()
    router = subprocess.Popen(
        [sys.executable, "-m", "dicontrol.cli.main", "router", "--listen", endpoint],
        stdout=(tmp_path / "router.log").open("w"),
        stderr=subprocess.STDOUT,
    )
    first = None
    try:
        wait_for_tcp(endpoint, 15.0, router)
        first = subprocess.Popen(
            [sys.executable, "-m", "dicontrol.cli.main", "up", "--connect", endpoint, "--arm", "left"]
            + ["--robot", "planar2r", "--mode", "realtime", "--pd-loop", "drive", "--duration", "60"],
            stdout=(tmp_path / "first.log").open("w"),
            stderr=subprocess.STDOUT,
        )
        bus = ZenohBus.open(BusOptions(connect=(endpoint,)), "watcher")
        try:
            deadline = time.monotonic() + 60
            while not bus.alive(Keys("left").alive("agent1"), timeout_s=0.5):
                assert time.monotonic() < deadline and first.poll() is None, (tmp_path / "first.log").read_text()
            again = subprocess.run(
                [sys.executable, "-m", "dicontrol.cli.main", "up", "--connect", endpoint, "--arm", "left"]
                + ["--robot", "planar2r"],
                capture_output=True,
                text=True,
                timeout=60,
            )
            assert again.returncode == 2 and "arm 'left' already has one" in again.stderr, again.stderr[-2000:]
            alive = sorted(k.split("/")[-1] for k in bus.alive(Keys("left").alive("*"), timeout_s=1.0))
            assert alive == ["agent0", "agent1", "orchestrator", "plant"]
        finally:
            bus.close()
        assert first.poll() is None  # still running
        first.send_signal(signal.SIGINT)
        assert first.wait(timeout=60) == 0, (tmp_path / "first.log").read_text()[-3000:]
    finally:
        if first is not None and first.poll() is None:
            first.kill()
        router.terminate()
        router.wait(timeout=10)
