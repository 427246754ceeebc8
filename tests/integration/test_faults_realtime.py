"""Faults on real processes in real time: SIGKILL an agent, then the plant, during `dic up --restart`.

Each fault is detected (liveliness tokens, the command timeout), the arm stays put under gravity, and
once the part is back the arm is where it was and at the commanded stiffness. The detection times
measured here are printed (pytest -s); docs/robustness.md states the targets asserted here.
"""

import subprocess
import time

import numpy as np
import pytest

from dicontrol.bus.zenoh_bus import BusOptions
from dicontrol.launch.client import SystemClient
from tests.integration.up_process import finish_up, kill_part, start_up

pytestmark = pytest.mark.integration

EXCURSION_BOUND_M = 5e-3  # the tip under gravity, from a fault to 2 s after the part is back


def _tip(pairs):
    return np.array([p[1].pos for p in pairs])


def _up(tmp_path, duration, *extra):
    return start_up(
        tmp_path, "--robot", "planar3r", "--mode", "realtime", "--duration", str(duration), "--restart", *extra
    )


def _finish(proc, tmp_path):
    code, out, stats = finish_up(proc, tmp_path)
    assert code == 0, out[-3000:]
    return out, stats


def _stats_when_back(client, part):
    """A restarted part's live statistics, once it answers (its start takes 1.5 to 2 s here, more when loaded)."""
    deadline = time.monotonic() + 30.0
    while True:
        try:
            return client.stats(part, timeout_s=0.5)
        except Exception:
            assert time.monotonic() < deadline, f"{part} did not come back"
            time.sleep(0.1)


def _rejoined(client, part, after_k):
    """The step a restarted agent joined at, once it has (its statistics say so)."""
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        try:
            joined = client.stats(part, timeout_s=0.5).joined_at
        except Exception:  # not back yet
            joined = None
        if joined is not None and joined > after_k:
            return joined
        time.sleep(0.1)
    raise AssertionError(f"{part} did not rejoin")


def test_each_part_killed_in_real_time_comes_back_and_the_arm_stays_put_at_its_stiffness(tmp_path):
    """SIGKILL agent 1, the plant, the orchestrator and the router in turn, each restarted by `dic up --restart`.

    On the drives (--pd-loop drive): with each joint's PD in its agent, six processes on two cores hold real
    time only while the machine is otherwise idle (a loaded full-suite run saw a 12.9 mm excursion); the
    drive split holds it (docs/performance.md). The lost agent's drive holds its last command until the
    command timeout, then the plant brakes; the restarted agent rejoins, the brakes come off, and the arm is
    back where it was at its stiffness; the other joints' drive commands stayed on time but for a few."""
    proc, endpoint = _up(tmp_path, 26, "--pd-loop", "drive")
    try:
        with SystemClient(BusOptions(connect=(endpoint,)), "arm", 3) as client:
            client.wait_pair(2000, 60.0)
            before = _tip(client.pairs_since(1500)).mean(axis=0)
            killed_agent = kill_part(endpoint, "agent --joint 1")
            k_agent = client.pairs[-1][0].k
            rejoin = _rejoined(client, "agent1", k_agent)
            client.wait_pair(rejoin + 2000, 60.0)  # 2 s after the rejoin: back, at the commanded stiffness
            fault_agent = client.pairs_since(k_agent)
            client.set_wrench([5.0, 0.0, 0.0], [0.0, 0.0, 0.0])
            k_push = client.pairs[-1][0].k
            client.wait_pair(k_push + 1500, 60.0)
            pushed = _tip(client.pairs_since(k_push + 1000)).mean(axis=0)
            client.set_wrench([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
            client.wait_pair(client.pairs[-1][0].k + 1500, 60.0)
            plant_after_agent = client.stats("plant", timeout_s=2.0)  # the first plant's, before it is killed
            killed_plant = kill_part(endpoint, "plant")
            k_plant = client.pairs[-1][0].k
            client.wait_pair(k_plant + 2500, 60.0)
            killed_orchestrator = kill_part(endpoint, "orchestrator")
            k_orchestrator = client.pairs[-1][0].k
            client.wait_pair(k_orchestrator + 2500, 60.0)
            fault_others = client.pairs_since(k_plant)
            rows_before = _stats_when_back(client, "orchestrator").distributions
            k_router = client.pairs[-1][0].k
            subprocess.run(["pkill", "-9", "-f", f"router --listen {endpoint}"], check=True)
    finally:
        out, stats = _finish(proc, tmp_path)
    assert stats["up"]["restarts"] == {"agent1": 1, "plant": 1, "orchestrator": 1, "router": 1}

    tips = np.concatenate([_tip(fault_agent), _tip(fault_others)])
    assert np.isfinite(tips).all()
    excursion = float(np.max(np.linalg.norm(tips - before, axis=1)))
    back = float(np.linalg.norm(_tip(fault_agent[-50:]).mean(axis=0) - before))
    end = float(np.linalg.norm(_tip(fault_others[-50:]).mean(axis=0) - before))
    stiffness = 5.0 / (pushed - before)[0]
    print(
        f"\ntip excursion {excursion * 1e3:.3f} mm over the faults; {back * 1e3:.3f} mm off 2 s after agent 1 "
        f"rejoined, then a stiffness in x of {stiffness:.0f} N/m (commanded 400); {end * 1e3:.3f} mm off at the end"
    )
    assert excursion < EXCURSION_BOUND_M
    assert back < 0.5e-3 and end < 0.5e-3
    assert stiffness == pytest.approx(400.0, rel=0.1)

    # the lost joint's periods were late from its death to its rejoin; the others' stayed on time but for a few
    assert plant_after_agent.pd_loop == "drive"
    late = plant_after_agent.late_commands
    assert late[1] > 10 and max(late[0], late[2]) <= 14, late

    # the agent's peers: its token vanished within milliseconds, terms dropped, then taken back
    for j in (0, 2):
        events = stats[f"agent{j}"]["events"]
        lost = [e for e in events if e["event"] == "peer_token" and e["peer"] == 1 and not e["alive"]]
        assert lost, events
        print(
            f"agent{j} saw agent1's token vanish {(lost[0]['monotonic_s'] - killed_agent) * 1e3:.1f} ms "
            "after the SIGKILL"
        )
        assert lost[0]["monotonic_s"] - killed_agent < 0.5
        kinds = [(e["event"], e.get("reason")) for e in events if e["event"] in ("dropped", "restored")]
        assert ("dropped", "token") in kinds and ("restored", "token") in kinds
        for part, killed in (("plant", killed_plant), ("orchestrator", killed_orchestrator)):
            seen = [e for e in events if e["event"] == f"{part}_token" and not e["alive"]]
            assert seen, events
            print(
                f"agent{j} heard the {part}'s token vanish {(seen[0]['monotonic_s'] - killed) * 1e3:.1f} ms after "
                "the SIGKILL"
            )
            assert seen[0]["monotonic_s"] - killed < 0.5
    # the plant restarted resumed the arm's step count, braked, and released once the commands came
    plant = stats["plant"]
    assert plant["resumed_at"] > k_plant
    assert plant["steps"] == 26000 and plant["safe_stop"] is None and plant["lost_brake"] is None
    brakes = [(e["event"], e.get("reason")) for e in plant["events"] if e["event"] in ("brake", "release")]
    assert brakes == [("brake", "resumed"), ("release", None)]  # neither the orchestrator nor the router braked it
    assert "brakes released" in out
    # the first plant braked the lost agent's joint after the command timeout
    assert "the newest command of joint(s) [1] is more than" in out
    # the orchestrator started again scheduled rows from the posture; after the router's death it reconnected
    # and its rows reached the agents: of those due (every 100 steps), most came (the new router's start
    # takes 1.5 to 2 s here; without reconnection none would)
    assert stats["agent0"]["gains_version"] == stats["orchestrator"]["distributions"]
    due = (26000 - k_router) / 100
    assert stats["orchestrator"]["distributions"] - rows_before > due / 2, (k_router, rows_before)


def test_with_every_link_through_the_router_a_lost_router_brakes_the_arm_until_it_is_back(tmp_path):
    """With every link through the router, a killed router brakes the arm until it is back; the tip stays put."""
    proc, endpoint = _up(tmp_path, 10, "--via-router")
    try:
        with SystemClient(BusOptions(connect=(endpoint,)), "arm", 3) as client:
            client.wait_pair(2000, 60.0)
            before = _tip(client.pairs_since(1500)).mean(axis=0)
            killed = time.monotonic()
            subprocess.run(["pkill", "-9", "-f", f"router --listen {endpoint}"], check=True)
            client.wait_pair(client.pairs[-1][0].k + 3000, 60.0)  # reconnected to the new router
            after = _tip(client.pairs[-200:]).mean(axis=0)
    finally:
        out, stats = _finish(proc, tmp_path)
    assert stats["up"]["restarts"] == {"router": 1}
    plant = stats["plant"]
    brakes = [e for e in plant["events"] if e["event"] in ("brake", "release")]
    # braked at the start until every agent commands, then for the router
    assert [(e["event"], e.get("reason")) for e in brakes] == [
        ("brake", "start"),
        ("release", None),
        ("brake", "lost command"),
        ("release", None),
    ]
    assert plant["lost_brake"] is None and plant["safe_stop"] is None
    brakes = brakes[2:]
    assert brakes[0]["joints"]  # the first joint(s) whose commands stopped: all of them, soon after
    moved = np.linalg.norm(after - before)
    print(
        f"\nrouter killed: brakes on {(brakes[0]['monotonic_s'] - killed) * 1e3:.0f} ms later, off "
        f"{(brakes[1]['monotonic_s'] - killed) * 1e3:.0f} ms later; the tip {moved * 1e3:.3f} mm from where it was"
    )
    assert moved < 0.5e-3
