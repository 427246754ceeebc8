"""Real-time mode: the plant steps on the wall clock and never waits; every part reports its loop statistics."""

import json
import subprocess
import sys

import pytest

from dicontrol.launch.launcher import free_tcp_endpoint

pytestmark = pytest.mark.integration


def test_realtime_run_reports_consistent_statistics(tmp_path):
    """`dic up --mode realtime --pd-loop agent --stats-json`: the plant ran every step of the duration, no joint
    was on time more often than its agent computed, success rates are shares, the loop timing is there for every
    part, and each part says what scheduling the OS granted (SCHED_FIFO here, as root; or why not)."""
    stats_path = tmp_path / "stats.json"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "up",
            "--robot",
            "planar3r",
            "--mode",
            "realtime",
            "--pd-loop",
            "agent",  # a command every step: the counts below are the agent split's (auto would take drive here)
            "--duration",
            "1",
            "--listen",
            free_tcp_endpoint(),
            "--stats-json",
            str(stats_path),
            "--rt-priority",
            "5",
            "--cpus",
            "0,1",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    stats = json.loads(stats_path.read_text())
    assert set(stats) == {"plant", "orchestrator", "agent0", "agent1", "agent2", "up"}
    assert stats["up"] == {"restarts": {}, "deaths": []}  # the supervisor's record: nothing died
    plant = stats["plant"]
    assert plant["steps"] == 1000 and plant["mode"] == "realtime"
    assert len(plant["late_commands"]) == 3 and len(plant["command_success_rate"]) == 3
    loop = plant["loop"]
    assert loop["nominal_period_us"] == 1000.0 and loop["iterations"] + loop["deadline_misses"] >= 999
    assert loop["period_us"]["p50"] <= loop["period_us"]["p99"] <= loop["period_us"]["max"]
    for i in range(3):
        agent = stats[f"agent{i}"]
        assert 0 <= plant["late_commands"][i] <= 1000
        # the longest run of held commands: none without a late one, never more than all of them
        assert (plant["longest_late_streak"][i] == 0) == (plant["late_commands"][i] == 0)
        assert plant["longest_late_streak"][i] <= plant["late_commands"][i]
        assert 1000 - plant["late_commands"][i] <= agent["steps"] <= 1001  # on time only with a fresh command
        assert 0.0 <= plant["command_success_rate"][i] <= 1.0
        assert agent["loop"]["iterations"] == agent["steps"] and agent["held_commands"] == 0
        granted = agent["scheduling"]
        assert granted["rt_priority"] == 4 or "rt_refused" in granted
        assert granted["cpus"] == [0, 1] or "cpus_refused" in granted
    assert plant["scheduling"]["rt_priority"] == 5 or "rt_refused" in plant["scheduling"]
    assert "late commands per joint" in res.stderr


def test_status_lists_every_part_alive_with_its_statistics(running_system_of_module):
    """`dic status --json` from another process sees all five parts alive and each one's counters."""
    cfg, system, client, endpoint = running_system_of_module
    res = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "status", "--connect", endpoint, "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    snap = json.loads(res.stdout)
    parts = {"plant", "orchestrator", "agent0", "agent1", "agent2"}
    assert set(snap["alive"]) == parts and set(snap["parts"]) == parts
    assert snap["parts"]["plant"]["k"] > 0 and snap["parts"]["agent1"]["steps"] > 0
    table = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "status", "--connect", endpoint, "--count", "1"],
        capture_output=True,
        text=True,
        timeout=60,
    ).stdout
    assert "late commands" in table and "orchestrator" in table
    est = snap["parts"]["orchestrator"]["wrench_estimate"]  # at rest, nothing pushes: the estimate is ~0
    assert est is not None and max(abs(v) for v in est["force"]) < 0.5, est
    assert "wrench felt: force [" in table


def test_a_part_reaches_the_bus_through_a_zenoh_configuration_file(running_system_of_module, tmp_path):
    """`--zenoh-config FILE` (standard Zenoh JSON5) instead of --connect: the client finds every part."""
    cfg, system, client, endpoint = running_system_of_module
    conf = tmp_path / "client.json5"
    conf.write_text(json.dumps({"mode": "client", "connect": {"endpoints": [endpoint]}}))  # JSON is JSON5
    res = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "status", "--zenoh-config", str(conf), "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0, res.stderr
    assert "plant" in json.loads(res.stdout)["alive"]
    bad = tmp_path / "bad.json5"
    bad.write_text("{ mode: ")
    res = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "status", "--zenoh-config", str(bad), "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2 and "cannot read the Zenoh configuration" in res.stderr
