"""`dic up` as a supervisor: a part that dies is named; with --restart an agent or the orchestrator is started
again and the run goes on to its end."""

import json
import signal
import subprocess
import sys

import pytest

from bus.zenoh_bus import BusOptions
from launching.client import SystemClient
from launching.launcher import free_tcp_endpoint, wait_for_tcp

pytestmark = pytest.mark.integration


def _up(tmp_path, *extra, duration="6"):
    endpoint = free_tcp_endpoint()
    stats = tmp_path / "stats.json"
    # to a file, not a pipe: every part writes there, and a full pipe would stall them
    log = open(tmp_path / "up.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "dic_cli.main", "up", "--robot", "planar3r", "--duration", duration,
                             "--listen", endpoint, "--stats-json", str(stats), *extra],
                            stdout=log, stderr=subprocess.STDOUT, text=True)
    wait_for_tcp(endpoint, timeout_s=30.0)
    return proc, endpoint, stats


def _kill(endpoint, pattern, at_step, client):
    """SIGKILL the part whose command line has ``pattern`` once the arm has reached ``at_step``."""
    client.wait_pair(at_step, 90.0)
    pids = subprocess.run(["pgrep", "-f", f"{pattern} --connect {endpoint}"], capture_output=True,
                          text=True).stdout.split()
    assert len(pids) == 1, pids
    subprocess.run(["kill", "-9", pids[0]], check=True)


def test_restart_brings_back_an_agent_and_the_orchestrator(tmp_path):
    proc, endpoint, stats_path = _up(tmp_path, "--restart")
    try:
        with SystemClient(BusOptions(connect=(endpoint,)), "arm", 3) as client:
            _kill(endpoint, "agent --joint 1", 1000, client)
            _kill(endpoint, "orchestrator", 3000, client)
        proc.wait(timeout=240)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=60)
    out = (tmp_path / "up.log").read_text()
    assert proc.returncode == 0, out[-3000:]
    assert "agent1 died (killed by SIGKILL)" in out and "orchestrator died (killed by SIGKILL)" in out
    stats = json.loads(stats_path.read_text())
    assert stats["up"]["restarts"] == {"agent1": 1, "orchestrator": 1}
    assert stats["plant"]["steps"] == 6000 and stats["plant"]["safe_stop"] is None
    agent1 = stats["agent1"]
    assert agent1["joined_at"] >= 1000  # the restarted one
    # it did not wait for the peers' samples sent before it listened: no lockstep step was held up for them
    assert "proceeds without angle" not in out
    assert stats["orchestrator"]["distributions"] > 1  # the new orchestrator scheduled rows from the posture


def test_without_restart_a_dead_agent_stops_the_run_and_is_named(tmp_path):
    proc, endpoint, _ = _up(tmp_path, duration="30")
    try:
        with SystemClient(BusOptions(connect=(endpoint,)), "arm", 3) as client:
            _kill(endpoint, "agent --joint 2", 500, client)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    out = (tmp_path / "up.log").read_text()
    assert proc.returncode == 1
    assert "agent2 (killed by SIGKILL) exited on its own; everything was stopped" in out
    assert "dic up --restart" in out
