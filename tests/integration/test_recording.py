"""Recordings that standard tools open: `dic up --record run.mcap`, `dic record`, `dic plot`, the live view.

Read back with the `mcap` package (and its protobuf decoder for Foxglove's message types).
"""

import base64
import json
import socket
import subprocess
import sys
import time

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from dicontrol.launch.in_process import InProcessSystem
from dicontrol.launch.launcher import free_tcp_endpoint, free_tcp_endpoints
from orchestrator.resolve import resolve_config

pytestmark = pytest.mark.integration

TOPICS = {
    "/joint_states",
    "/ee_pose",
    "/tf",
    "/scene",
    "/wrench",
    "/commands",
    "/gains",
    "/stats",
    "/log",
    "/wrench_estimate",
}


def _dic(*args, timeout=180):
    return subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", *args], capture_output=True, text=True, timeout=timeout
    )


def _messages(path, topics=None):
    with path.open("rb") as f:
        return [
            (c.topic, m.log_time, d)
            for _, c, m, d in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=topics)
        ]


def test_up_records_every_channel_at_simulation_time_and_the_states_are_the_runs(tmp_path):
    """dic up --record writes every channel at simulation time, the in-process run's states; dic plot draws them."""
    run = tmp_path / "run.mcap"
    res = _dic("up", "--robot", "planar3r", "--duration", "1.5", "--listen", free_tcp_endpoint(), "--record", str(run))
    assert res.returncode == 0, res.stderr[-2000:]
    with run.open("rb") as f:
        summary = make_reader(f).get_summary()
    topics = {c.topic: c for c in summary.channels.values()}
    assert set(topics) == TOPICS
    schemas = {summary.schemas[c.schema_id].name for c in topics.values() if c.schema_id}
    assert {"foxglove.JointStates", "foxglove.PoseInFrame", "foxglove.FrameTransforms", "foxglove.Log"} <= schemas

    states = _messages(run, ["/joint_states"])
    assert 295 <= len(states) <= 301  # 200 Hz of simulation time over 1.5 s, and the final state
    times = np.array([t for _, t, _ in states]) * 1e-9
    assert np.all(np.diff(times) > 0) and times[-1] == pytest.approx(1.5)
    assert np.allclose(times * 200, np.round(times * 200), atol=1e-6)  # log time = simulation time of a state
    # the distributed lockstep run is the in-process run, bit for bit: so is what was recorded of it
    ref = InProcessSystem(resolve_config("planar3r"))
    ref.run(1500)
    last = states[-1][2]
    assert [j.name for j in last.joints] == ["j1", "j2", "j3"]
    assert [j.position for j in last.joints] == ref.sim.data.qpos.tolist()

    gains = [json.loads(d) for _, _, d in _raw(run, "/gains")]
    assert {g["joint"] for g in gains} == {0, 1, 2} and max(g["version"] for g in gains) >= 15
    finals = {json.loads(d)["part"] for _, _, d in _raw(run, "/stats") if json.loads(d)["final"]}
    assert finals == {"plant", "orchestrator", "agent0", "agent1", "agent2"}
    lines = [(d.name, d.message) for _, _, d in _messages(run, ["/log"])]
    assert any(name == "plant" and msg.startswith("plant up") for name, msg in lines), lines
    assert any(name == "agent1" and "agent 1 up" in msg for name, msg in lines)

    out = tmp_path / "figures"
    res = _dic("plot", str(run), "--out", str(out))
    assert res.returncode == 0, res.stderr[-2000:]
    made = sorted(p.name for p in out.glob("*.png"))
    assert made == ["run_commands.png", "run_joints.png", "run_tip.png"]
    assert all((out / m).stat().st_size > 10_000 for m in made)


def _chain(frames, child):
    """The world pose (position, rotation matrix) of ``child`` from the recorded parent -> child transforms."""
    import mujoco

    pos, R = np.zeros(3), np.eye(3)
    while child != "world":
        f = frames[child]
        quat = np.array([f.rotation.w, f.rotation.x, f.rotation.y, f.rotation.z])
        R_f = np.zeros(9)
        mujoco.mju_quat2Mat(R_f, quat)
        R_f = R_f.reshape(3, 3)
        t = np.array([f.translation.x, f.translation.y, f.translation.z])
        pos, R = R_f @ pos + t, R_f @ R
        child = f.parent_frame_id
    return pos, R


def test_the_whole_arm_is_in_the_recording_its_frames_mujocos_kinematics(tmp_path):
    """/tf holds every body of panda (and the ee under its body), chained back to world they are MuJoCo's
    forward kinematics at the recorded joint state; /scene draws each body's geoms; the equilibrium frame is
    the end effector at the equilibrium posture (the wrench's arrow: tests/recording/test_scene.py)."""
    import mujoco

    from dicontrol.model.mujoco_model import load_mujoco_model
    from dicontrol.model.robots import get_robot

    run = tmp_path / "run.mcap"
    q0 = [0.2, -0.3, 0.2, -2.2, 0.3, 2.0, 0.5]  # not the catalogue's
    res = _dic(
        "up",
        "--robot",
        "panda",
        "--pd-loop",
        "drive",
        "--duration",
        "1.0",
        "--q0",
        ",".join(map(str, q0)),
        "--listen",
        free_tcp_endpoint(),
        "--record",
        str(run),
    )
    assert res.returncode == 0, res.stderr[-2000:]
    spec = get_robot("panda")
    model = load_mujoco_model(spec)
    data = mujoco.MjData(model)
    states = {t: d for _, t, d in _messages(run, ["/joint_states"])}
    tfs = [(t, d) for _, t, d in _messages(run, ["/tf"])]
    bodies = {model.body(b).name for b in range(1, model.nbody)}
    checked = 0
    for t, d in tfs:
        frames = {f.child_frame_id: f for f in d.transforms}
        if "equilibrium" in frames or t not in states:
            continue
        assert set(frames) == bodies | {"ee"}
        data.qpos[:] = [j.position for j in states[t].joints]
        mujoco.mj_kinematics(model, data)
        for b in range(1, model.nbody):
            pos, R = _chain(frames, model.body(b).name)
            assert np.abs(pos - data.xpos[b]).max() < 1e-12 and np.abs(R - data.xmat[b].reshape(3, 3)).max() < 1e-12
        pos, R = _chain(frames, "ee")
        site = model.site(spec.ee_site).id
        assert np.abs(pos - data.site_xpos[site]).max() < 1e-12
        checked += 1
    assert checked > 150  # every state of the run
    equilibria = [d.transforms[0] for _, d in tfs if d.transforms[0].child_frame_id == "equilibrium"]
    data.qpos[:] = q0  # the equilibrium posture
    mujoco.mj_kinematics(model, data)
    last = equilibria[-1].translation
    assert np.abs(np.array([last.x, last.y, last.z]) - data.site_xpos[site]).max() < 1e-12
    scenes = [d for _, _, d in _messages(run, ["/scene"])]
    geometry = {e.frame_id for s in scenes for e in s.entities if e.id.startswith("body:")}
    assert geometry == {model.body(int(model.geom_bodyid[g])).name for g in range(model.ngeom)}


def _raw(path, topic):
    with path.open("rb") as f:
        return [(c.topic, m.log_time, m.data) for _, c, m in make_reader(f).iter_messages(topics=[topic])]


def test_record_attaches_to_a_running_arm(running_system, tmp_path):
    """dic record attaches to a running arm and records its joint states and every part's live counters."""
    cfg, system, client, endpoint = running_system
    out = tmp_path / "attached.mcap"
    res = _dic("record", "--out", str(out), "--connect", endpoint, "--duration", "2")
    assert res.returncode == 0, res.stderr[-2000:]
    states = _messages(out, ["/joint_states"])
    assert len(states) > 50
    live = [json.loads(d) for _, _, d in _raw(out, "/stats")]
    assert {s["part"] for s in live} >= {"plant", "agent0", "orchestrator"}  # the counters, each second


def test_bad_recording_requests_are_refused_with_a_reason(tmp_path):
    """A recording of another format, a file that is no recording and a missing one exit 2 with a reason."""
    res = _dic("up", "--robot", "planar3r", "--duration", "0.1", "--record", str(tmp_path / "run.csv"))
    assert res.returncode == 2 and "chosen by the extension: .mcap" in res.stderr
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    res = _dic("plot", str(junk))
    assert res.returncode == 2 and "is not a dic recording that can be read" in res.stderr
    res = _dic("plot", str(tmp_path / "missing.mcap"))
    assert res.returncode == 2 and "no such recording" in res.stderr


def test_the_live_view_speaks_foxglove_websocket(tmp_path):
    """A WebSocket handshake with Foxglove's subprotocol is accepted, and the server advertises the channels."""
    router, live = free_tcp_endpoints(2)
    port = int(live.rsplit(":", 1)[1])
    log = open(tmp_path / "up.log", "w")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "up",
            "--robot",
            "planar3r",
            "--duration",
            "30",
            "--listen",
            router,
            "--live",
            str(port),
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                sock = socket.create_connection(("127.0.0.1", port), timeout=2)
                break
            except OSError:
                assert time.monotonic() < deadline, (tmp_path / "up.log").read_text()[-3000:]
                time.sleep(0.2)
        key = base64.b64encode(b"0123456789abcdef").decode()
        sock.sendall(
            (
                f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                "Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
            ).encode()
        )
        reply = b""
        while b"\r\n\r\n" not in reply:
            reply += sock.recv(4096)
        head = reply.split(b"\r\n\r\n")[0].decode()
        assert head.startswith("HTTP/1.1 101") and "foxglove.sdk.v1" in head
        body = reply.split(b"\r\n\r\n", 1)[1]
        while b"/joint_states" not in body:  # the server's first frames: serverInfo, then its channels
            chunk = sock.recv(65536)
            assert chunk, body[:500]
            body += chunk
        assert b'"op":"serverInfo"' in body and b'"op":"advertise"' in body
        sock.close()
    finally:
        proc.terminate()
        proc.wait(timeout=60)
