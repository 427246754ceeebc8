"""zenoh-cli, installed from PyPI, on a real router: `zenoh subscribe --decoder dic` prints dic's messages as
JSON (a bad one with its reason), and `zenoh put --encoder dic` pushes what a part accepts."""

import json
import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from dicontrol.bus.zenoh_bus import BusOptions, open_session
from dicontrol.launch.launcher import free_tcp_endpoint
from dicontrol.protocol import wire

pytestmark = pytest.mark.integration

ZENOH = Path(sys.executable).with_name("zenoh")


@pytest.fixture
def router():
    if not ZENOH.exists() and shutil.which("zenoh") is None:
        pytest.skip("zenoh-cli is not installed (the dev extra)")
    endpoint = free_tcp_endpoint()
    session = open_session(BusOptions(connect=(), listen=(endpoint,), mode="router"))
    yield endpoint, session
    session.close()


def test_subscribe_shows_dic_messages_and_put_pushes_the_arm(router):
    """zenoh subscribe shows a message as JSON, a forged one with its reason; zenoh put sends a wrench parts decode."""
    endpoint, session = router
    cli = [str(ZENOH if ZENOH.exists() else "zenoh"), "--mode", "client", "--connect", endpoint]
    sub = subprocess.Popen(
        [*cli, "subscribe", "--decoder", "dic", "-k", "dic/**"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    lines: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [lines.put(line) for line in sub.stdout], daemon=True).start()
    try:
        sense = wire.encode_sense(wire.Sense(11, 0.011, 0.25, -0.5, 2.0))
        got = None
        deadline = time.monotonic() + 20
        while got is None and time.monotonic() < deadline:  # until the subscriber is declared
            session.put("dic/arm/joint/1/sense", sense)
            try:
                got = json.loads(lines.get(timeout=0.5))
            except queue.Empty:
                pass
        assert got == {
            "key": "dic/arm/joint/1/sense",
            "kind": "sense",
            "joint": 1,
            "message": {"k": 11, "t": 0.011, "q": 0.25, "dq": -0.5, "tau": 2.0, "brake": False},
        }
        session.put("dic/arm/joint/1/cmd", b"\x93\x01\x02\x03")  # [1, 2, 3], a forged command: shown, refused
        bad = json.loads(lines.get(timeout=10))
        while bad["kind"] != "cmd":
            bad = json.loads(lines.get(timeout=10))
        assert bad["refused"].startswith("cmd: protocol version 1") and "message" not in bad

        heard: queue.Queue[bytes] = queue.Queue()
        wrench_sub = session.declare_subscriber("dic/arm/plant/wrench", lambda s: heard.put(s.payload.to_bytes()))
        put = subprocess.run(
            [
                *cli,
                "put",
                "--encoder",
                "dic",
                "-k",
                "dic/arm/plant/wrench",
                "-v",
                '{"force": [0, 0, -5], "torque": [0, 0, 0]}',
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert put.returncode == 0, put.stderr
        payload = heard.get(timeout=10)
        assert wire.decode_wrench(payload, 100.0, 10.0) == wire.Wrench((0.0, 0.0, -5.0), (0.0, 0.0, 0.0))
        wrench_sub.undeclare()
    finally:
        sub.terminate()
        sub.wait(timeout=10)
