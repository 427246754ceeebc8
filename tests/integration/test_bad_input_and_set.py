"""Bad messages on any key are counted and never applied; `dic set` steers a running arm."""

import math
import subprocess
import sys
import time

import msgpack
import pytest

from dicontrol.protocol.keys import Keys
from dicontrol.protocol.wire import PROTOCOL_VERSION as V

pytestmark = pytest.mark.integration


def _advance(client, steps=200):
    k = client.wait_pair(0, 30)[0].k
    return client.wait_pair(k + steps, 60)[0].k


def test_bad_messages_are_rejected_counted_and_not_applied(running_system_of_module):
    """Malformed wrench, gain row, command, and impossible steps are refused with a reason; the arm keeps running."""
    cfg, system, client, _ = running_system_of_module
    keys = Keys(cfg.arm)
    put = client.bus.session.put
    put(keys.plant_wrench, msgpack.packb({"force": [math.nan, 0, 0], "torque": [0, 0, 0]}))
    put(keys.plant_wrench, msgpack.packb({"force": [1e6, 0, 0], "torque": [0, 0, 0]}))
    put(keys.plant_wrench, b"not msgpack at all")
    put(keys.cmd(0), msgpack.packb([V, 0, 0.0, "x"]))
    put(keys.sense(2), msgpack.packb([V, 10**9, 1e6, 0.0, 0.0, 0.0, False]))  # well-formed, but no such step
    put(keys.angle(0), msgpack.packb([V, 10**9, 1e6, 0.0, 0.0, 0.0]))  # likewise
    put(
        keys.gains(1),
        msgpack.packb(
            {
                "v": V,
                "version": 99,
                "k_apply": 0,
                "t_apply": 0.0,
                "joint": 1,
                "stiffness_row": [1.0, 2.0],
                "damping_row": [0.0, 0.0],
                "q_d": [0.0, 0.0],
                "decoupler": True,
                "dq_d": [0.0, 0.0],
                "inertia_row": [0.0, 0.0],
                "set_count": 0,
            }
        ),
    )  # complete, rows for 2 joints
    _advance(client)
    plant = client.stats("plant")
    assert plant.rejected[keys.plant_wrench] == 3
    assert plant.rejected[keys.cmd(0)] == 1
    assert "finite" in plant.last_reason[keys.plant_wrench] or "msgpack" in plant.last_reason[keys.plant_wrench]
    assert plant.wrench == (0.0,) * 6
    agent = client.stats("agent1")
    assert agent.rejected[keys.gains(1)] == 1 and "3 elements" in agent.last_reason[keys.gains(1)]
    assert agent.rejected[keys.angle(0)] == 1 and "steps ahead of the plant" in agent.last_reason[keys.angle(0)]
    assert agent.gains_version != 99
    agent2 = client.stats("agent2")
    assert agent2.rejected[keys.sense(2)] == 1 and "jumps ahead" in agent2.last_reason[keys.sense(2)]
    assert not system.failed()
    client.set_wrench([2.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    _advance(client, 50)
    assert client.stats("plant").wrench[:3] == (2.0, 0.0, 0.0)


def test_set_switches_the_decoupler_and_refuses_bad_values(running_system_of_module):
    """`dic set --decoupler off` reaches every agent at the announced step; a bad list is refused."""
    cfg, system, client, endpoint = running_system_of_module
    reply = client.set(decoupler=False)
    client.wait_pair(reply["effective_k"] + 10, 60)
    for i in range(3):
        assert client.agent_stats(i).decoupler is False
    res = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "set", "--connect", endpoint, "--stiffness", "1,2"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2
    assert "stiffness needs 3 values (x, z, phi), got 2" in res.stderr
    assert client.stats("orchestrator").rejected[Keys(cfg.arm).set_request] == 1


def test_a_restarted_agent_gets_its_row_and_the_arm_goes_on(running_system_of_module):
    """SIGKILL agent 1, start it again by hand: it fetches its row and lockstep resumes."""
    cfg, system, client, endpoint = running_system_of_module
    _advance(client, 100)
    system.procs["agent1"].kill()
    system.procs["agent1"].wait()
    stalled = client.wait_pair(0, 10)[0].k
    time.sleep(0.5)
    assert client.wait_pair(0, 10)[0].k - stalled < 50  # lockstep waits for the missing agent
    system.procs["agent1"] = subprocess.Popen(
        [sys.executable, "-m", "dicontrol.cli.main", "agent", "--joint", "1", "--connect", endpoint],
        stdout=open(system.log_file.name, "ab"),
        stderr=subprocess.STDOUT,
    )
    k = _advance(client, 500)
    assert k >= stalled + 500
    assert client.agent_stats(1).gains_version is not None


def test_set_without_an_orchestrator_says_so_at_once():
    """Only a router and a client: `dic set` names the missing orchestrator instead of timing out."""
    from dicontrol.bus.zenoh_bus import BusOptions, open_session
    from dicontrol.common.errors import DicError
    from dicontrol.launch.client import SystemClient
    from dicontrol.launch.launcher import free_tcp_endpoint

    endpoint = free_tcp_endpoint()
    router = open_session(BusOptions(connect=(), listen=(endpoint,), mode="router"))
    try:
        with SystemClient(BusOptions(connect=(endpoint,)), "arm") as client:
            start = time.monotonic()
            with pytest.raises(DicError, match="the orchestrator is not running"):
                client.set(decoupler=False)
            assert time.monotonic() - start < 4.0
    finally:
        router.close()


@pytest.mark.parametrize("role", ["orchestrator", "plant"])
def test_a_second_orchestrator_or_plant_is_refused_and_the_arm_goes_on(running_system_of_module, role):
    """`dic orchestrator` or `dic plant` started on an arm that has one exits 2 naming the one alive, and the arm
    runs on as before (the same rows, the same plant)."""
    cfg, system, client, endpoint = running_system_of_module
    rows_before = client.stats("orchestrator").distributions
    args = ["--robot", cfg.robot] if role == "orchestrator" else []
    res = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", role, "--connect", endpoint, *args],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2, res.stderr[-2000:]
    assert f"{role}: arm {cfg.arm!r} already has one" in res.stderr
    k = _advance(client, 300)
    assert not system.failed() and client.stats("plant").k >= k
    assert client.stats("orchestrator").distributions > rows_before


def test_a_second_plants_sensing_and_a_second_orchestrators_rows_are_refused_and_shown(running_system_of_module):
    """Over real processes, without the secure profile: another session echoes joint 0's sensing and rows, valid
    and in time, for 1.5 s. Agent 0 refuses every echo it gets as a second plant's or orchestrator's, counts them,
    and goes on following its own plant and orchestrator; `dic status` shows the refusals; the arm runs on."""
    from dicontrol.bus.zenoh_bus import BusOptions
    from tests.integration.second_sender import echo_from_a_second_session

    cfg, system, client, endpoint = running_system_of_module
    before = client.stats("agent0")
    echoed = echo_from_a_second_session(BusOptions(connect=(endpoint,)), cfg.arm, 0, 1.5)
    k = _advance(client, 300)
    after = client.stats("agent0")
    assert echoed["sense"] > 100 and echoed["gains"] >= 1, echoed
    refused = {role: after.second_senders[role] - before.second_senders.get(role, 0) for role in after.second_senders}
    # every echo that reached agent 0 was refused (a few may still be in flight when the session closes)
    assert echoed["sense"] * 0.9 <= refused["plant"] <= echoed["sense"], (refused, echoed)
    assert 1 <= refused["orchestrator"] <= echoed["gains"]
    assert after.plant_source == before.plant_source is not None
    assert "from a second plant" in after.last_reason[Keys(cfg.arm).sense(0)]
    assert not system.failed() and client.stats("plant").k >= k
    res = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "status", "--connect", endpoint, "--count", "1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0 and "REFUSED" in res.stdout and "from a second plant" in res.stdout, res.stdout
