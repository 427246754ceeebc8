"""Stopping `dic up`: Ctrl-C in a terminal, SIGINT or SIGTERM to it alone each end every part within 2 s,
exit 0, and leave every part's final statistics."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from dicontrol.launch.client import SystemClient
from dicontrol.launch.launcher import free_tcp_endpoint, wait_for_tcp

PARTS = {"plant", "orchestrator", "agent0", "agent1", "agent2"}


@pytest.mark.integration
@pytest.mark.parametrize(
    "how, args",
    [
        ("ctrl-c", ("--mode", "realtime")),  # SIGINT to the whole process group, as a terminal sends it
        ("sigint", ("--mode", "realtime", "--pd-loop", "drive")),
        ("sigterm", ()),
    ],
)
def test_up_stops_cleanly_on_every_signal_with_every_parts_statistics(tmp_path, how, args):
    """Ctrl-C, SIGINT or SIGTERM ends dic up and every part within 2 s, exit 0, with every part's statistics written."""
    endpoint = free_tcp_endpoint()
    stats_path = tmp_path / "stats.json"
    log = open(tmp_path / "up.log", "w")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "up",
            "--robot",
            "planar3r",
            "--listen",
            endpoint,
            "--stats-json",
            str(stats_path),
            *args,
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        wait_for_tcp(endpoint, timeout_s=30.0, proc=proc, what="dic up")
        from dicontrol.bus.zenoh_bus import BusOptions

        with SystemClient(BusOptions(connect=(endpoint,)), "arm", 3) as client:
            client.wait_pair(500, 60.0)  # every part up, the arm running for half a second
        start = time.monotonic()
        if how == "ctrl-c":
            os.killpg(proc.pid, signal.SIGINT)
        else:
            proc.send_signal(signal.SIGINT if how == "sigint" else signal.SIGTERM)
        code = proc.wait(timeout=30.0)
        took = time.monotonic() - start
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        log.close()
    output = (tmp_path / "up.log").read_text()
    assert code == 0, output[-3000:]
    assert "killing it" not in output and "Traceback" not in output, output[-3000:]
    assert took < 2.0, f"{how}: every part ended only after {took:.1f} s"
    stats = json.loads(stats_path.read_text())
    assert PARTS <= set(stats), sorted(stats)
    assert stats["plant"]["steps"] > 0 and len(stats["plant"]["late_commands"]) == 3
    alive = subprocess.run(
        ["pgrep", "-f", "--", f"--connect {endpoint}"], capture_output=True, text=True
    ).stdout.split()
    assert not alive, f"parts left running: {alive}"


@pytest.mark.integration
def test_the_parts_of_a_killed_dic_up_end_with_it(tmp_path):
    """SIGKILL to `dic up` itself (no chance to stop its parts): each part gets SIGTERM from the kernel as its
    supervisor dies (they ignore Ctrl-C, so nothing else would end them) and is gone within seconds."""
    endpoint = free_tcp_endpoint()
    log = open(tmp_path / "up.log", "w")
    proc = subprocess.Popen(
        [sys.executable, "-m", "dicontrol.cli.main", "up", "--robot", "planar2r", "--listen", endpoint],
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    try:
        wait_for_tcp(endpoint, timeout_s=30.0, proc=proc, what="dic up")
        from dicontrol.bus.zenoh_bus import BusOptions

        with SystemClient(BusOptions(connect=(endpoint,)), "arm", 2) as client:
            client.wait_pair(200, 60.0)
        parts = subprocess.run(
            ["pgrep", "-f", "--", f"--connect {endpoint}"], capture_output=True, text=True
        ).stdout.split()
        assert len(parts) >= 4, parts  # orchestrator, plant, two agents
        proc.kill()
        proc.wait()
        deadline = time.monotonic() + 10.0
        while (
            left := subprocess.run(
                ["pgrep", "-f", "--", f"--connect {endpoint}"], capture_output=True, text=True
            ).stdout.split()
        ) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not left, f"parts outlived their supervisor: {left}"
    finally:
        os.killpg(proc.pid, signal.SIGKILL) if proc.poll() is None else None
        subprocess.run(["pkill", "-9", "-f", "--", f"--connect {endpoint}"], check=False)
        subprocess.run(["pkill", "-9", "-f", "--", f"--listen {endpoint}"], check=False)
        log.close()
