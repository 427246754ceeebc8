"""Faults on real processes in real time: SIGKILL an agent, then the plant, during `dic up --restart`.

Each fault is detected (liveliness tokens, the command timeout), the arm stays put under gravity, and
once the part is back the arm is where it was and at the commanded stiffness. The detection times
measured here are printed (pytest -s) and quoted in docs/design.md, Faults.
"""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from bus.zenoh_bus import BusOptions
from launching.client import SystemClient
from launching.launcher import free_tcp_endpoint, wait_for_tcp

pytestmark = pytest.mark.integration

EXCURSION_BOUND_M = 5e-3  # the tip under gravity, from a fault to 2 s after the part is back


def _kill(endpoint, pattern):
    pids = subprocess.run(["pgrep", "-f", f"{pattern} --connect {endpoint}"], capture_output=True,
                          text=True).stdout.split()
    assert len(pids) == 1, pids
    subprocess.run(["kill", "-9", pids[0]], check=True)
    return time.monotonic()


def _tip(pairs):
    return np.array([p[1].pos for p in pairs])


def test_an_agent_and_then_the_plant_killed_in_real_time_come_back_and_the_arm_stays_put(tmp_path):
    endpoint = free_tcp_endpoint()
    stats_path = tmp_path / "stats.json"
    log = open(tmp_path / "up.log", "w")
    proc = subprocess.Popen([sys.executable, "-m", "dic_cli.main", "up", "--robot", "planar3r", "--mode", "realtime",
                             "--duration", "16", "--listen", endpoint, "--stats-json", str(stats_path), "--restart"],
                            stdout=log, stderr=subprocess.STDOUT, text=True)
    try:
        wait_for_tcp(endpoint, timeout_s=30.0)
        with SystemClient(BusOptions(connect=(endpoint,)), "arm", 3) as client:
            client.wait_pair(2000, 60.0)
            before = _tip(client.pairs_since(1500)).mean(axis=0)
            killed_agent = _kill(endpoint, "agent --joint 1")
            k_agent = client.pairs[-1][0].k
            client.wait_pair(k_agent + 5000, 60.0)  # back, and 2 s more at least
            killed_plant = _kill(endpoint, "plant")
            k_plant = client.pairs[-1][0].k
            client.wait_pair(k_plant + 2500, 60.0)
            pairs = client.pairs_since(k_agent)
        proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=60)
    out = (tmp_path / "up.log").read_text()
    assert proc.returncode == 0, out[-3000:]
    stats = json.loads(stats_path.read_text())
    assert stats["up"]["restarts"] == {"agent1": 1, "plant": 1}

    tips = _tip(pairs)
    assert np.isfinite(tips).all()
    excursion = float(np.max(np.linalg.norm(tips - before, axis=1)))
    end = float(np.linalg.norm(tips[-50:].mean(axis=0) - before))
    print(f"\ntip excursion {excursion * 1e3:.3f} mm over both faults; {end * 1e3:.3f} mm off at the end")
    assert excursion < EXCURSION_BOUND_M
    assert end < 0.5e-3

    # the agent's peers: its token vanished within milliseconds, terms dropped, then taken back
    for j in (0, 2):
        events = stats[f"agent{j}"]["events"]
        lost = [e for e in events if e["event"] == "peer_token" and e["peer"] == 1 and not e["alive"]]
        assert lost, events
        print(f"agent{j} saw agent1's token vanish {(lost[0]['monotonic_s'] - killed_agent) * 1e3:.1f} ms "
              "after the SIGKILL")
        assert lost[0]["monotonic_s"] - killed_agent < 0.5
        kinds = [(e["event"], e.get("reason")) for e in events if e["event"] in ("dropped", "restored")]
        assert ("dropped", "token") in kinds and ("restored", "token") in kinds
        plant_lost = [e for e in events if e["event"] == "plant_token" and not e["alive"]]
        assert plant_lost and plant_lost[0]["monotonic_s"] - killed_plant < 0.5
    # the plant restarted resumed the arm's step count, braked, and released once the commands came
    plant = stats["plant"]
    assert plant["resumed_at"] > k_plant
    assert plant["steps"] == 16000 and plant["safe_stop"] is None and plant["lost_brake"] is None
    brakes = [e["event"] for e in plant["events"] if e["event"] in ("brake", "release")]
    assert brakes[:2] == ["brake", "release"]
    assert "brakes released" in out
    # the first plant braked the lost agent's joint after the command timeout
    assert "no command from joint(s) [1]" in out
