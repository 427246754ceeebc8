"""The secure profile on a real router: TLS with mutual authentication, a password per role, access rules.

A client without credentials cannot connect; an authenticated client without the role cannot command
a joint, send gain rows, push the arm or change its impedance (the arm does not move); the operator
can. The attack is the one that moved the tip by 142 mm in 5 s on the insecure profile: answer every
sensing of joint 0 with 40 N m.
"""

import json
import time

import numpy as np
import pytest
import zenoh

from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus, open_session, zenoh_config
from dicontrol.common.errors import BusTimeout
from dicontrol.launch.client import SystemClient
from dicontrol.launch.launcher import free_tcp_endpoint, launch, wait_for_tcp
from dicontrol.protocol.keys import DEFAULT_ARM, Keys
from dicontrol.protocol.wire import Command, decode_sense, encode_command
from dicontrol.security.profile import config_file, make_profile, role_dir, tls_endpoint
from orchestrator.resolve import resolve_config

pytestmark = pytest.mark.integration


@pytest.fixture(scope="module")
def secure_system(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("secure")
    certs = tmp / "certs"
    make_profile(certs)
    cfg = resolve_config("planar3r")
    system = launch(cfg, free_tcp_endpoint(), log_path=tmp / "system.log", secure=certs)
    try:
        with SystemClient(
            BusOptions(connect=(system.endpoint,), config_file=config_file(certs, cfg.arm, "viewer")), cfg.arm, 3
        ) as watcher:

            def check():
                assert not system.exited(), f"parts exited while starting: {system.exited()}"

            watcher.wait_pair(50, 60.0, check)  # every part is up, through TLS and the access rules
            yield cfg, system, certs, watcher
    finally:
        codes = system.stop()
        print((tmp / "system.log").read_text()[-3000:])
        assert all(c == 0 for c in codes.values()), codes


def _as(certs, role, endpoint):
    return BusOptions(connect=(endpoint,), config_file=config_file(certs, DEFAULT_ARM, role))


def _tip_after(watcher, steps):
    """The tip's position [m] once the arm has gone ``steps`` further."""
    k = watcher.wait_pair(0, 30.0)[0].k
    return np.array(watcher.wait_pair(k + steps, 60.0)[1].pos)


def _attack_joint0(bus_opts, keys, seconds):
    """Answer every sensing of joint 0 with 40 N m for ``seconds`` (wall); return how many were sent."""
    bus = ZenohBus.open(bus_opts, "attacker")
    pub = bus.publisher(keys.cmd(0))
    sent = 0

    def on_sense(msg):
        nonlocal sent
        s = decode_sense(msg.payload)
        pub.put(encode_command(Command(s.k, s.t, 40.0)), stamp=s.k)
        sent += 1

    bus.subscribe(keys.sense(0), on_sense)
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        bus.wait(0.1)
    bus.close()
    return sent


def test_a_client_without_credentials_cannot_connect(secure_system):
    """A client without credentials, or on plain TCP, cannot open a session with the secure router."""
    cfg, system, certs, _ = secure_system
    with pytest.raises(ConnectionError, match="cannot open a Zenoh client session"):
        ZenohBus.open(BusOptions(connect=(system.endpoint,)), "stranger")
    plain = system.endpoint.replace("tls/", "tcp/")  # the router listens on TLS only
    with pytest.raises(ConnectionError):
        ZenohBus.open(BusOptions(connect=(plain,), config_file=config_file(certs, DEFAULT_ARM, "operator")), "plain")


@pytest.mark.parametrize("role", ["viewer", "agent1"])
def test_a_role_without_the_right_cannot_move_joint_0(secure_system, role):
    """The viewer, and agent 1 (a real role, but not joint 0's), answer joint 0's sensing: not delivered."""
    cfg, system, certs, watcher = secure_system
    keys = Keys(cfg.arm)
    before = _tip_after(watcher, 10)
    sent = _attack_joint0(_as(certs, role, system.endpoint), keys, 2.0)
    after = _tip_after(watcher, 10)
    assert sent > 100  # it did read the sensing (read-only is allowed) and did answer
    assert np.linalg.norm(after - before) < 0.5e-3, f"the tip moved {np.linalg.norm(after - before) * 1e3:.2f} mm"
    with SystemClient(_as(certs, "operator", system.endpoint), cfg.arm) as operator:
        plant = operator.stats("plant")
    assert keys.cmd(0) not in plant.rejected  # never reached the plant at all


def test_only_the_operator_pushes_the_arm_and_changes_its_impedance(secure_system):
    """A viewer's push, set request and forged gain row change nothing; the operator's push and set take effect."""
    cfg, system, certs, watcher = secure_system
    with SystemClient(_as(certs, "viewer", system.endpoint), cfg.arm, 3) as viewer:
        start = _tip_after(watcher, 10)
        viewer.set_wrench([10.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        assert np.linalg.norm(_tip_after(watcher, 1500) - start) < 0.5e-3
        with pytest.raises(BusTimeout, match="only the operator role may ask"):
            viewer.set(decoupler=False)
        bus = ZenohBus.open(_as(certs, "viewer", system.endpoint), "forger")  # a gain row of its own
        bus.publisher(Keys(cfg.arm).gains(0)).put(b"\x93\x05\x01\x02", stamp=0)
        bus.close()
    with SystemClient(_as(certs, "operator", system.endpoint), cfg.arm, 3) as operator:
        assert "gains" not in str(operator.stats("agent0").rejected)  # the forged row never reached agent 0
        assert operator.stats("orchestrator").set_count == 0
        operator.set_wrench([10.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        pushed = _tip_after(watcher, 1500)
        assert (pushed - start)[0] == pytest.approx(10.0 / cfg.stiffness[0], rel=0.1)  # 25 mm at 400 N/m
        operator.set_wrench([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        reply = operator.set(decoupler=True)
        assert reply["ok"] and operator.stats("orchestrator").set_count == 1


def test_the_wrench_estimate_flows_under_the_access_rules(secure_system):
    """Every agent's external torque reaches the orchestrator, whose estimate reaches a viewer."""
    cfg, system, certs, watcher = secure_system
    with SystemClient(_as(certs, "viewer", system.endpoint), cfg.arm, 3, cfg=cfg) as viewer:
        k = viewer.wait_pair(0, 30.0)[0].k
        viewer.wait_pair(k + 300, 60.0)
        assert len(viewer.estimates_since(k)) >= 2  # 10 Hz by default
        assert viewer.stats("orchestrator").estimates > 2


def test_the_insecure_default_says_so(tmp_path):
    """A router started without the secure profile says, right after it listens, that it is insecure."""
    import subprocess
    import sys

    router = subprocess.Popen(
        [sys.executable, "-m", "dicontrol.cli.main", "router", "--listen", free_tcp_endpoint()],
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = ""
        while "router listening" not in line:
            line = router.stderr.readline()
            assert line, "the router exited"
        assert "INSECURE: no access control, authentication or encryption" in router.stderr.readline()
    finally:
        router.terminate()
        router.wait(timeout=30)


def test_the_attack_does_move_the_arm_with_joint_0s_own_credentials(secure_system):
    """The control: the same attacker holding agent 0's certificate and password is let through."""
    cfg, system, certs, watcher = secure_system
    before = _tip_after(watcher, 10)
    sent = _attack_joint0(_as(certs, "agent0", system.endpoint), Keys(cfg.arm), 2.0)
    moved = np.linalg.norm(_tip_after(watcher, 10) - before)
    print(f"\nwith agent 0's credentials: {sent} commands of 40 N m, the tip moved {moved * 1e3:.1f} mm")
    assert moved > 5e-3


@pytest.mark.parametrize("presented", ["router", "viewer", "operator", "agent0"])
def test_only_the_routers_certificate_can_serve_tls(tmp_path, presented):
    """A Zenoh router listening with ``presented``'s certificate and key: a plant connecting with its own files
    completes the handshake only when they are the router's. Every other role's certificate is valid for a TLS
    client only, so whoever holds the viewer's, the operator's or an agent's files cannot pose as the router; and
    no role but the router's is given listening keys."""
    certs = tmp_path / "certs"
    make_profile(certs)
    assert all(
        "listen_certificate" not in config_file(certs, DEFAULT_ARM, r).read_text()
        for r in ("plant", "viewer", "agent0")
    )
    endpoint = tls_endpoint(free_tcp_endpoint())
    fake = zenoh_config(
        BusOptions(mode="router", listen=(endpoint,), config_file=config_file(certs, DEFAULT_ARM, presented))
    )
    fake.insert_json5(
        "transport/link/tls/listen_private_key",
        json.dumps(str(role_dir(certs, DEFAULT_ARM, presented) / f"{presented}.key")),
    )
    fake.insert_json5(
        "transport/link/tls/listen_certificate",
        json.dumps(str(role_dir(certs, DEFAULT_ARM, presented) / f"{presented}.pem")),
    )
    # it checks the passwords as the router does: only the certificate differs
    fake.insert_json5("transport/auth/usrpwd", json.dumps({"dictionary_file": str(certs / "users.txt")}))
    with zenoh.open(fake):
        plant = BusOptions(connect=(endpoint,), config_file=config_file(certs, DEFAULT_ARM, "plant"))
        if presented == "router":
            open_session(plant).close()
        else:
            with pytest.raises(ConnectionError, match="cannot open a Zenoh client session"):
                open_session(plant).close()


def test_the_viewers_oversized_query_changes_nothing(tmp_path):
    """The viewer sends one `get` of every part's statistics carrying 100 MB to an arm held in real time (planar2r,
    drives, the secure profile): answered or not, no part is lost, no joint is braked again, the plant keeps
    stepping, and a small query is answered by every part as before. (The queryables do not read the payload, so
    they are never handed a copy of it.)"""
    certs = tmp_path / "certs"
    make_profile(certs)
    cfg = resolve_config("planar2r", mode="realtime", pd_loop="drive")
    system = launch(cfg, free_tcp_endpoint(), log_path=tmp_path / "system.log", secure=certs)
    keys = Keys(cfg.arm)
    try:
        with SystemClient(_as(certs, "operator", system.endpoint), cfg.arm, 2) as operator:
            operator.wait_pair(500, 60.0)
            before = operator.plant_stats()  # braked at the start until every joint's commands flowed
            viewer = ZenohBus.open(_as(certs, "viewer", system.endpoint), "viewer")
            try:
                viewer.query(keys.stats_all, payload=b"x" * 100_000_000, timeout_s=2.0)
                time.sleep(1.0)
                assert len(viewer.query(keys.stats_all, payload=b"small", timeout_s=2.0)) == 4
            finally:
                viewer.close()
            alive = {k.split("/")[-1] for k in operator.bus.alive(keys.alive("*"))}
            assert {"plant", "orchestrator", "agent0", "agent1"} <= alive
            plant = operator.plant_stats()
            assert plant.braked_steps == before.braked_steps and plant.k > before.k + 1000
            assert plant.lost_brake is None and plant.safe_stop is None
            assert not system.exited()
    finally:
        codes = system.stop()
    assert all(c == 0 for c in codes.values()), (codes, (tmp_path / "system.log").read_text()[-3000:])


def test_the_routers_file_alone_makes_it_listen_on_tls_on_loopback(tmp_path):
    """`dic router --zenoh-config DIR/router.json5` without --listen listens where the file says, TLS on
    127.0.0.1 at Zenoh's port, and a plant's files connect there (before, the file named no endpoint and Zenoh
    bound every interface over plain TCP)."""
    import socket
    import subprocess
    import sys

    with socket.socket() as probe:
        if probe.connect_ex(("127.0.0.1", 7447)) == 0:
            pytest.skip("something already listens on 127.0.0.1:7447")
    certs = tmp_path / "certs"
    make_profile(certs)
    router = subprocess.Popen(
        [sys.executable, "-m", "dicontrol.cli.main", "router", "--zenoh-config", str(certs / "router.json5")],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
    )
    try:
        wait_for_tcp("tls/127.0.0.1:7447", timeout_s=15.0, proc=router)
        open_session(
            BusOptions(connect=("tls/127.0.0.1:7447",), config_file=config_file(certs, DEFAULT_ARM, "plant"))
        ).close()
    finally:
        router.terminate()
        router.wait(timeout=10)


def test_a_second_plant_and_orchestrator_with_their_own_credentials_are_refused(secure_system):
    """Under the secure profile the router lets the plant's and the orchestrator's credentials put sensing and
    rows, so a second plant or orchestrator with those files gets its messages to the agents: there the sender
    lock refuses every one (another session than the one followed) and counts it; the arm runs on."""
    from tests.integration.second_sender import echo_from_a_second_session

    cfg, system, certs, watcher = secure_system
    with SystemClient(_as(certs, "operator", system.endpoint), cfg.arm, 3) as operator:
        before = operator.stats("agent0")
        sense = echo_from_a_second_session(_as(certs, "plant", system.endpoint), cfg.arm, 0, 1.0)
        rows = echo_from_a_second_session(_as(certs, "orchestrator", system.endpoint), cfg.arm, 0, 1.5)
        k = watcher.wait_pair(0, 30.0)[0].k
        watcher.wait_pair(k + 300, 60.0)
        after = operator.stats("agent0")
    assert sense["sense"] > 100 and rows["gains"] >= 1, (sense, rows)
    assert after.second_senders["plant"] - before.second_senders["plant"] >= 0.9 * sense["sense"]
    assert after.second_senders["orchestrator"] - before.second_senders["orchestrator"] >= 1
    assert after.plant_source == before.plant_source and not system.exited()


def test_ros_node_tokens_are_limited_to_their_owners_node_names(tmp_path):
    """rmw_zenoh's liveliness tokens through a secure router: the bridge's credentials declare only its own node's
    (dic_<arm>) and its topics'; the operator's declare any node's but a bridge's; a viewer sees exactly the
    allowed ones (before, both roles could declare any @ros2_lv token and so pose as any ROS node)."""
    import subprocess
    import sys

    certs = tmp_path / "certs"
    make_profile(certs)
    endpoint = tls_endpoint(free_tcp_endpoint())
    router = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "router",
            "--listen",
            endpoint,
            "--zenoh-config",
            str(certs / "router.json5"),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.STDOUT,
    )

    def token(node, topic=""):
        return f"@ros2_lv/0/aa11/0/{1 if topic else 0}/{'MP' if topic else 'NN'}/%/%/{node}" + (
            f"/{topic}/sensor_msgs::msg::dds_::JointState_/RIHS01_0/::,10:,:,:,," if topic else ""
        )

    try:
        wait_for_tcp(endpoint, timeout_s=15.0, proc=router)
        sessions = {r: open_session(_as(certs, r, endpoint)) for r in ("ros2-bridge", "operator", "viewer")}
        cases = [
            ("ros2-bridge", token("dic_arm"), True),
            ("ros2-bridge", token("dic_arm", "joint_states"), True),
            ("ros2-bridge", token("teleop"), False),  # the bridge posing as another node
            ("operator", token("teleop"), True),
            ("operator", token("teleop", "joint_states"), True),
            ("operator", token("dic_arm"), False),  # the operator posing as the bridge
        ]
        for role, key, allowed in cases:
            t = sessions[role].liveliness().declare_token(key)
            time.sleep(0.3)
            got = {str(r.ok.key_expr) for r in sessions["viewer"].liveliness().get("@ros2_lv/**", timeout=2.0) if r.ok}
            assert (key in got) == allowed, (role, key, got)
            t.undeclare()
            time.sleep(0.1)
        for session in sessions.values():
            session.close()
    finally:
        router.terminate()
        router.wait(timeout=10)
