"""`dic up` as a supervisor: a part that dies is named; with --restart an agent or the orchestrator is started
again and the run goes on to its end."""

import pytest

from dicontrol.bus.zenoh_bus import BusOptions
from dicontrol.launch.client import SystemClient
from tests.integration.up_process import finish_up, kill_part, start_up

pytestmark = pytest.mark.integration


def _kill(endpoint, pattern, at_step, client):
    """SIGKILL the part whose command line has ``pattern`` once the arm has reached ``at_step``."""
    client.wait_pair(at_step, 90.0)
    kill_part(endpoint, pattern)


def test_restart_brings_back_an_agent_and_the_orchestrator(tmp_path):
    """With --restart a killed agent and a killed orchestrator are named and started again; the run ends as due."""
    proc, endpoint = start_up(tmp_path, "--robot", "planar3r", "--duration", "6", "--restart")
    try:
        with SystemClient(BusOptions(connect=(endpoint,)), "arm", 3) as client:
            _kill(endpoint, "agent --joint 1", 1000, client)
            _kill(endpoint, "orchestrator", 3000, client)
    finally:
        code, out, stats = finish_up(proc, tmp_path, timeout_s=240)
    assert code == 0, out[-3000:]
    assert "agent1 died (killed by SIGKILL)" in out and "orchestrator died (killed by SIGKILL)" in out
    assert stats["up"]["restarts"] == {"agent1": 1, "orchestrator": 1}
    assert stats["plant"]["steps"] == 6000 and stats["plant"]["safe_stop"] is None
    agent1 = stats["agent1"]
    assert agent1["joined_at"] >= 1000  # the restarted one
    # it did not wait for the peers' samples sent before it listened: no lockstep step was held up for them
    assert "proceeds without angle" not in out
    assert stats["orchestrator"]["distributions"] > 1  # the new orchestrator scheduled rows from the posture


def test_without_restart_a_dead_agent_stops_the_run_and_is_named(tmp_path):
    """Without --restart a killed agent stops the run with exit 1, named, and the message suggests --restart."""
    proc, endpoint = start_up(tmp_path, "--robot", "planar3r", "--duration", "30")
    try:
        with SystemClient(BusOptions(connect=(endpoint,)), "arm", 3) as client:
            _kill(endpoint, "agent --joint 2", 500, client)
    finally:
        code, out, _ = finish_up(proc, tmp_path)
    assert code == 1
    assert "agent2 (killed by SIGKILL) exited on its own; everything was stopped" in out
    assert "dic up --restart" in out
