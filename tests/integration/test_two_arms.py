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


def test_with_per_arm_credentials_one_arms_roles_move_no_other_arm(tmp_path):
    """Two arms (left, right; planar2r, lockstep) on one router with a profile made for both (`dic certs --arm
    left --arm right`): left's operator pushes and asks `dic set` of right, left's agent 0 answers right's joint 0
    with 40 N m (reading right's sensing through right's viewer), and left's viewer subscribes to right's keys.
    Right's tip stays within 0.5 mm, its orchestrator applies no set and its plant sees no command of the forger,
    and left's viewer hears nothing of right; right's own operator's push moves it as programmed, so the test can
    tell."""
    import numpy as np

    from dicontrol.common.errors import DicError
    from dicontrol.launch.client import SystemClient
    from dicontrol.launch.launcher import launch
    from dicontrol.protocol.wire import Command, decode_sense, encode_command
    from dicontrol.security.profile import config_file, make_profile
    from orchestrator.resolve import resolve_config

    certs = tmp_path / "certs"
    make_profile(certs, arms=("left", "right"))
    left_cfg = resolve_config("planar2r", arm="left")
    right_cfg = resolve_config("planar2r", arm="right")
    left = launch(left_cfg, free_tcp_endpoint(), log_path=tmp_path / "left.log", secure=certs)
    right = None

    def as_(arm, role):
        return BusOptions(connect=(left.endpoint,), config_file=config_file(certs, arm, role))

    try:
        right = launch(right_cfg, left.endpoint, log_path=tmp_path / "right.log", start_router=False, secure=certs)
        with SystemClient(as_("right", "viewer"), "right", 2) as watcher:

            def tip_after(steps):
                k = watcher.wait_pair(0, 60.0)[0].k
                return np.array(watcher.wait_pair(k + steps, 60.0)[1].pos)

            start = tip_after(50)
            # left's operator: a push and a set request on right
            with SystemClient(as_("left", "operator"), "right", 2) as stranger:
                stranger.set_wrench([10.0, 0.0, 0.0], [0.0, 0.0, 0.0])
                with pytest.raises(DicError, match="no liveliness token dic/right/alive/orchestrator"):
                    stranger.set(decoupler=False)  # it cannot even see right's orchestrator
                # and asked straight, past the client's own check, the router passes no request to right's
                replies = stranger.bus.query(Keys("right").set_request, b"\x80", timeout_s=1.0)
                assert replies == []

            # left's agent 0 answers right's joint 0, from right's sensing read by right's viewer
            reader = ZenohBus.open(as_("right", "viewer"), "reader")
            forger = ZenohBus.open(as_("left", "agent0"), "forger")
            pub = forger.publisher(Keys("right").cmd(0))
            sent = 0

            def forge(msg):
                nonlocal sent
                s = decode_sense(msg.payload)
                pub.put(encode_command(Command(s.k, s.t, 40.0)), stamp=s.k)
                sent += 1

            reader.subscribe(Keys("right").sense(0), forge)
            # left's viewer listens to everything of right's
            heard = []
            spy = ZenohBus.open(as_("left", "viewer"), "spy")
            spy.subscribe("dic/right/**", lambda msg: heard.append(msg.key))
            # a put shaped as a ROS topic's sample (an operator may put those on any ROS domain) but under right's
            # keys: left's operator's is refused by the router, right's own is not (so the check can tell)
            owners_view: list[str] = []
            reader.subscribe("dic/right/x/**", lambda msg: owners_view.append(msg.key))
            ros_shaped = "dic/right/x/wrench/geometry_msgs::msg::dds_::WrenchStamped_/y"
            for arm in ("left", "right"):
                intruder = ZenohBus.open(as_(arm, "operator"), f"{arm}-ros")
                time.sleep(0.3)
                intruder.publisher(ros_shaped).put(arm.encode())
                time.sleep(0.3)
                intruder.close()
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline:  # the sessions' callbacks run in their wait
                reader.wait(0.05)
                spy.wait(0.0)
            moved = tip_after(10)
            reader.close()
            forger.close()
            spy.close()
            assert sent > 100  # the forger did answer
            assert np.linalg.norm(moved - start) < 0.5e-3, (
                f"right's tip moved {np.linalg.norm(moved - start) * 1e3:.2f} mm"
            )
            assert heard == [] and owners_view == [ros_shaped]
            with SystemClient(as_("right", "operator"), "right", 2) as owner:
                assert owner.stats("orchestrator").set_count == 0
                assert Keys("right").cmd(0) not in owner.stats("plant").rejected  # never reached right's plant
                owner.set_wrench([10.0, 0.0, 0.0], [0.0, 0.0, 0.0])
                pushed = tip_after(1500)
                assert (pushed - start)[0] == pytest.approx(10.0 / right_cfg.stiffness[0], rel=0.1)
            assert not left.exited() and not right.exited()
    finally:
        codes = {**(right.stop() if right is not None else {}), **left.stop()}
        print(
            (tmp_path / "left.log").read_text()[-2000:], (tmp_path / "right.log").read_text()[-2000:] if right else ""
        )
    assert all(c == 0 for c in codes.values()), codes
