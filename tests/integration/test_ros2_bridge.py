"""`dic ros2-bridge` on a running arm, read and pushed as a ROS 2 node over rmw_zenoh would: samples on
rmw_zenoh's keys with its attachment, decoded by rosbags (not by dic's encoder); liveliness tokens that
`ros2 topic list` reads; a WrenchStamped built by rosbags moves the arm, bad ones are refused and counted.
(No ROS 2 installation here: a real `ros2 topic echo` was not run.)"""

import math
import queue
import signal
import struct
import subprocess
import sys
import time

import pytest

from dicontrol.bus.zenoh_bus import BusOptions, open_session

pytestmark = pytest.mark.integration

HASH = {
    "sensor_msgs/msg/JointState": "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
    "tf2_msgs/msg/TFMessage": "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    "geometry_msgs/msg/WrenchStamped": "RIHS01_8dc3deaf06b2ab281f9f9a742a8961c328ca7cec16e3fd6586d3a5c83fa78f77",
}
JOINT_STATES = f"0/joint_states/sensor_msgs::msg::dds_::JointState_/{HASH['sensor_msgs/msg/JointState']}"
TF = f"0/tf/tf2_msgs::msg::dds_::TFMessage_/{HASH['tf2_msgs/msg/TFMessage']}"
WRENCH = f"0/wrench/geometry_msgs::msg::dds_::WrenchStamped_/{HASH['geometry_msgs/msg/WrenchStamped']}"


def _wrench(ts, force, frame="world"):
    t = ts.types
    vec = t["geometry_msgs/msg/Vector3"]
    msg = t["geometry_msgs/msg/WrenchStamped"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=frame),
        wrench=t["geometry_msgs/msg/Wrench"](force=vec(x=force[0], y=force[1], z=force[2]), torque=vec(x=0, y=0, z=0)),
    )
    return bytes(ts.serialize_cdr(msg, "geometry_msgs/msg/WrenchStamped"))


def test_the_bridge_speaks_rmw_zenoh_and_a_ros_wrench_pushes_the_arm(running_system_of_module):
    """The bridge speaks rmw_zenoh (keys, attachment, tokens); a ROS wrench pushes the arm, bad ones are refused: not
    finite, another frame, no attachment, a replayed sequence number, a source time 10 s old."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    for ros_type, digest in HASH.items():  # the keys above carry the distribution's hashes
        assert ts.hash_rihs01(ros_type) == digest
    cfg, system, client, endpoint = running_system_of_module
    session = open_session(BusOptions(connect=(endpoint,)))
    samples: queue.Queue = queue.Queue()
    subs = [
        session.declare_subscriber(
            key,
            lambda s: samples.put(
                (str(s.key_expr), s.payload.to_bytes(), s.attachment.to_bytes() if s.attachment else None)
            ),
        )
        for key in (JOINT_STATES, TF)
    ]
    bridge = subprocess.Popen(
        [sys.executable, "-m", "dicontrol.cli.main", "ros2-bridge", "--connect", endpoint, "--duration", "60"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        seen: dict[str, list] = {JOINT_STATES: [], TF: []}
        deadline = time.monotonic() + 30
        while (len(seen[JOINT_STATES]) < 5 or not seen[TF]) and time.monotonic() < deadline:
            try:
                key, payload, extra = samples.get(timeout=1.0)
            except queue.Empty:
                continue
            seen[key].append((payload, extra))
        assert len(seen[JOINT_STATES]) >= 5 and seen[TF], "no sample on rmw_zenoh's keys"
        js = ts.deserialize_cdr(seen[JOINT_STATES][-1][0], "sensor_msgs/msg/JointState")
        assert list(js.name) == ["j1", "j2", "j3"] and len(js.position) == 3 and all(map(math.isfinite, js.position))
        # the attachment: int64 sequence (one more each sample), int64 timestamp [ns], length 16, a 16-byte GID
        parsed = [struct.unpack("<qqB16s", extra) for _, extra in seen[JOINT_STATES]]
        assert all(n == 16 for _, _, n, _ in parsed) and len({gid for *_, gid in parsed}) == 1
        sequences = [s for s, *_ in parsed]
        assert sequences == list(range(sequences[0], sequences[0] + len(sequences)))
        assert abs(parsed[-1][1] - time.time_ns()) < 60e9
        tf = ts.deserialize_cdr(seen[TF][-1][0], "tf2_msgs/msg/TFMessage")
        assert {t.child_frame_id for t in tf.transforms} == {"link1", "link2", "link3", "ee"}

        tokens = {str(r.ok.key_expr) for r in session.liveliness().get("@ros2_lv/0/**", timeout=5.0) if r.ok}
        assert any("/NN/%/%/dic_arm" in t for t in tokens), tokens
        assert any("/MP/%/%/dic_arm/%joint_states/sensor_msgs::msg::dds_::JointState_/" in t for t in tokens)
        assert any("/MS/%/%/dic_arm/%wrench/geometry_msgs::msg::dds_::WrenchStamped_/" in t for t in tokens)

        gid = bytes(range(16))
        k0 = client.wait_pair(0, 5.0)[0].k
        publisher = session.declare_publisher(WRENCH)
        for seq, (force, frame, extra) in enumerate(
            [
                ((0.0, 0.0, float("nan")), "world", True),  # refused: not finite
                ((0.0, 0.0, -5.0), "tool0", True),  # refused: another frame
                ((0.0, 0.0, -5.0), "world", False),  # refused: no attachment
                ((0.0, 0.0, -5.0), "world", True),  # applied
            ],
            start=1,
        ):
            att = struct.pack("<qqB", seq, time.time_ns(), 16) + gid
            publisher.put(_wrench(ts, force, frame), attachment=att if extra else None)
        # refused: the applied sample again (its sequence number replayed), and a later one sent 10 s ago
        publisher.put(_wrench(ts, (0.0, 0.0, -9.0)), attachment=struct.pack("<qqB", 4, time.time_ns(), 16) + gid)
        old = time.time_ns() - 10 * 10**9
        publisher.put(_wrench(ts, (0.0, 0.0, -9.0)), attachment=struct.pack("<qqB", 5, old, 16) + gid)
        applied = None
        deadline = time.monotonic() + 20
        while applied is None and time.monotonic() < deadline:
            applied = next((st for st, _ in client.pairs_since(k0) if st.wrench[2] == -5.0), None)
            time.sleep(0.2)
        assert applied is not None and applied.wrench[:3] == (0.0, 0.0, -5.0)
        publisher.undeclare()
        bridge.send_signal(signal.SIGTERM)  # a stop signal ends it as Ctrl-C would, with its summary
        _, err = bridge.communicate(timeout=60)
        assert bridge.returncode == 0, err[-3000:]
        assert "applied 1 wrenches" in err, err[-2000:]
        assert "refused {'" + WRENCH + "': 5}" in err, err[-2000:]
        assert all(st.wrench[2] != -9.0 for st, _ in client.pairs_since(k0))  # neither the replay nor the stale one
        # the first refusal is logged with its reason (then at most one a second), the last in the summary
        assert "the wrench is not finite" in err and "(the last because: its source time is 10.0 s behind" in err
        client.set_wrench([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])  # the arm as the module's next test expects it
    finally:
        if bridge.poll() is None:
            bridge.terminate()
            bridge.wait(timeout=30)
        for s in subs:
            s.undeclare()
        session.close()


def test_up_with_ros2_runs_the_bridge_beside_the_arm_and_stops_it(tmp_path):
    """dic up --ros2 runs the bridge beside the arm, its joint states readable by ROS, and stops it with the run."""
    from dicontrol.launch.launcher import free_tcp_endpoint, wait_for_tcp

    endpoint = free_tcp_endpoint()
    up = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "up",
            "--robot",
            "planar2r",
            "--mode",
            "realtime",
            "--pd-loop",
            "drive",
            "--duration",
            "5",
            "--listen",
            endpoint,
            "--ros2",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_for_tcp(endpoint, 60.0, up)
        session = open_session(BusOptions(connect=(endpoint,)))
        got: queue.Queue = queue.Queue()
        sub = session.declare_subscriber(JOINT_STATES, lambda s: got.put(s.payload.to_bytes()))
        from rosbags.typesys import Stores, get_typestore

        js = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(got.get(timeout=30), "sensor_msgs/msg/JointState")
        assert list(js.name) == ["j1", "j2"]
        sub.undeclare()
        session.close()
        _, err = up.communicate(timeout=60)
    finally:
        if up.poll() is None:
            up.terminate()
            up.wait(timeout=30)
    assert up.returncode == 0, err[-3000:]
    assert "ros2-bridge: sent {'joint_states':" in err and "down: duration reached" in err


def test_the_bridge_has_its_own_role_in_the_secure_profile(tmp_path):
    """`dic up --secure --ros2`: the bridge speaks as its role ros2-bridge over TLS; a viewer reads its ROS
    samples; the operator's ROS wrench is applied, a viewer's never reaches the bridge (the router's rules)."""
    from rosbags.typesys import Stores, get_typestore

    from dicontrol.launch.launcher import free_tcp_endpoint, wait_for_tcp
    from dicontrol.protocol.keys import DEFAULT_ARM
    from dicontrol.security.profile import config_file, make_profile, tls_endpoint

    certs = tmp_path / "certs"
    make_profile(certs)
    endpoint = free_tcp_endpoint()
    ts = get_typestore(Stores.ROS2_JAZZY)
    up = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "up",
            "--robot",
            "planar2r",
            "--mode",
            "realtime",
            "--pd-loop",
            "drive",
            "--duration",
            "60",
            "--listen",
            endpoint,
            "--ros2",
            "--secure",
            "--certs",
            str(certs),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    tls = tls_endpoint(endpoint)
    try:
        wait_for_tcp(endpoint, 60.0, up)
        viewer = open_session(BusOptions(connect=(tls,), config_file=config_file(certs, DEFAULT_ARM, "viewer")))
        operator = open_session(BusOptions(connect=(tls,), config_file=config_file(certs, DEFAULT_ARM, "operator")))
        got: queue.Queue = queue.Queue()
        sub = viewer.declare_subscriber(JOINT_STATES, lambda s: got.put(s.payload.to_bytes()))
        assert list(ts.deserialize_cdr(got.get(timeout=40), "sensor_msgs/msg/JointState").name) == ["j1", "j2"]
        states: queue.Queue = queue.Queue()
        watch = viewer.declare_subscriber("dic/arm/plant/state", lambda s: states.put(s.payload.to_bytes()))
        gid = bytes(range(16))
        seq = 0  # one more each sample, as rmw_zenoh numbers them (the bridge refuses a number it has seen)
        for session, fz in [(viewer, -7.0), (operator, -3.0)]:
            pub = session.declare_publisher(WRENCH)
            for _ in range(3):
                seq += 1
                pub.put(_wrench(ts, (0.0, 0.0, fz)), attachment=struct.pack("<qqB", seq, time.time_ns(), 16) + gid)
                time.sleep(0.2)
            pub.undeclare()
        from dicontrol.protocol.wire import decode_state

        seen = set()
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and -3.0 not in seen:
            try:
                seen.add(decode_state(states.get(timeout=1.0), 2).wrench[2])
            except queue.Empty:
                pass
        assert -3.0 in seen and -7.0 not in seen, seen
        for s in (sub, watch):
            s.undeclare()
        viewer.close()
        operator.close()
        up.send_signal(signal.SIGTERM)  # stopped as Ctrl-C would: the bridge stops with the arm, with its summary
        _, err = up.communicate(timeout=90)
    finally:
        if up.poll() is None:
            up.terminate()
            up.wait(timeout=30)
    assert up.returncode == 0, err[-3000:]
    assert "applied 3 wrenches" in err, err[-3000:]  # the operator's three; the viewer's never arrived


def _pose(ts, position, quat_wxyz, frame="world"):
    t = ts.types
    w, x, y, z = quat_wxyz
    msg = t["geometry_msgs/msg/PoseStamped"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=0, nanosec=0), frame_id=frame),
        pose=t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=position[0], y=position[1], z=position[2]),
            orientation=t["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        ),
    )
    return bytes(ts.serialize_cdr(msg, "geometry_msgs/msg/PoseStamped"))


def test_an_equilibrium_pose_from_ros_moves_the_arm_and_the_felt_wrench_goes_out(running_system_of_module):
    """A PoseStamped on equilibrium_pose (franka_ros's name), built by rosbags, moves the equilibrium there (the
    orchestrator solves it); a non-unit quaternion and an unreachable pose are refused with their reasons; the
    torque sensors' wrench estimate comes out as a WrenchStamped rosbags decodes."""
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    pose_hash = ts.hash_rihs01("geometry_msgs/msg/PoseStamped")
    pose_key = f"0/equilibrium_pose/geometry_msgs::msg::dds_::PoseStamped_/{pose_hash}"
    felt_key = f"0/external_wrench/geometry_msgs::msg::dds_::WrenchStamped_/{HASH['geometry_msgs/msg/WrenchStamped']}"
    cfg, system, client, endpoint = running_system_of_module
    session = open_session(BusOptions(connect=(endpoint,)))
    felt: queue.Queue = queue.Queue()
    sub = session.declare_subscriber(felt_key, lambda s: felt.put(s.payload.to_bytes()))
    bridge = subprocess.Popen(
        [sys.executable, "-m", "dicontrol.cli.main", "ros2-bridge", "--connect", endpoint, "--duration", "60"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wrench = ts.deserialize_cdr(felt.get(timeout=30), "geometry_msgs/msg/WrenchStamped")
        assert wrench.header.frame_id == "world" and abs(wrench.wrench.force.x) < 1.0  # at rest: ~0
        st, ee = client.wait_pair(0, 5.0)
        target = (ee.pos[0] + 0.02, ee.pos[1], ee.pos[2] - 0.01)
        publisher = session.declare_publisher(pose_key)
        gid = bytes(range(16))
        for seq, (position, quat) in enumerate(
            [
                (target, (2.0 * ee.quat[0], *ee.quat[1:])),  # refused: not a unit quaternion
                ((5.0, 0.0, 0.0), ee.quat),  # refused by the orchestrator: out of reach
                (target, ee.quat),
            ],
            start=1,
        ):  # reached
            publisher.put(_pose(ts, position, quat), attachment=struct.pack("<qqB", seq, time.time_ns(), 16) + gid)
            time.sleep(0.3)  # one pose per EQUILIBRIUM_PERIOD_S reaches the orchestrator: the newest
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            _, ee = client.wait_pair(0, 5.0)
            if max(abs(a - b) for a, b in zip(ee.pos, target, strict=True)) < 5e-4:
                break
            time.sleep(0.2)
        assert max(abs(a - b) for a, b in zip(ee.pos, target, strict=True)) < 5e-4, (ee.pos, target)
        publisher.undeclare()
        bridge.send_signal(signal.SIGTERM)
        _, err = bridge.communicate(timeout=60)
        assert bridge.returncode == 0, err[-3000:]
        assert "norm" in err and "out of reach" in err, err[-3000:]
        assert "refused {'" + pose_key + "': 2}" in err, err[-2000:]
    finally:
        if bridge.poll() is None:
            bridge.terminate()
            bridge.wait(timeout=30)
        sub.undeclare()
        session.close()
