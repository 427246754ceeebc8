"""What an experiment does to the arm is fixed in simulated time: pushes and set requests name their step,
the plant and the orchestrator apply them there, and a paced client sees the states through its horizon."""

import numpy as np
import pytest

from dicontrol.common.errors import WireError
from dicontrol.launch.client import SystemClient, pace_lead_steps
from dicontrol.launch.in_process import InProcessSystem
from dicontrol.protocol import wire
from dicontrol.protocol.keys import Keys
from orchestrator.resolve import resolve_config


def _system(**overrides):
    cfg = resolve_config("planar3r", q_start=(0.6, -1.3, 0.5), **overrides)
    return cfg, InProcessSystem(cfg)


def test_the_wire_carries_the_step_and_refuses_what_is_not_one():
    """Pushes, step limits and set requests carry their step on the wire, and one that is no step is refused."""
    w = wire.decode_wrench(wire.encode_wrench(wire.Wrench((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), 42)), 10.0, 10.0)
    assert w.k == 42
    assert wire.decode_wrench(wire.encode_wrench(wire.Wrench((1.0, 0.0, 0.0), (0.0, 0.0, 0.0))), 10.0, 10.0).k is None
    for bad in (-1, True, 1.5, "3"):
        with pytest.raises(WireError, match="k must be a non-negative integer"):
            wire.decode_wrench(wire.encode_map({"force": [0, 0, 0], "torque": [0, 0, 0], "k": bad}), 10.0, 10.0)
    assert wire.decode_step_limit(wire.encode_step_limit(wire.StepLimit(7, 3))) == wire.StepLimit(7, 3)
    assert wire.decode_step_limit(wire.encode_step_limit(wire.StepLimit(None))) == wire.StepLimit(None, None)
    with pytest.raises(WireError, match="through must be"):
        wire.decode_step_limit(wire.encode_map({"through": -5, "push_k": None}))
    with pytest.raises(WireError, match="lacks fields"):
        wire.decode_step_limit(wire.encode_map({"through": 5}))
    assert wire.decode_set_request(wire.encode_map({"decoupler": False, "at_k": 9}))["at_k"] == 9
    with pytest.raises(WireError, match="set request is empty"):
        wire.decode_set_request(wire.encode_map({"at_k": 9}))
    with pytest.raises(WireError, match="at_k must be"):
        wire.decode_set_request(wire.encode_map({"decoupler": False, "at_k": -1}))


def test_a_push_applies_at_the_step_it_names_and_a_late_one_at_the_next():
    """A push applies at the step it names; one naming a step already past applies at the next, counted as late."""
    cfg, system = _system()
    pub = system.network.bus("tool").publisher(Keys(cfg.arm).plant_wrench)
    system.run(20)
    pub.put(wire.encode_wrench(wire.Wrench((3.0, 0.0, 0.0), (0.0, 0.0, 0.0), 30)), stamp=30)
    applied = []
    for _ in range(15):
        k = system.plant.k
        system.step()
        applied.append((k, system.plant.wrench_applied[0]))
    assert [k for k, f in applied if f == 3.0] == list(range(30, 35)) and applied[9] == (29, 0.0)
    pub.put(wire.encode_wrench(wire.Wrench((-2.0, 0.0, 0.0), (0.0, 0.0, 0.0), 10)), stamp=10)
    k = system.plant.k
    system.step()
    assert system.plant.wrench_applied[0] == -2.0 and system.plant.late_pushes == 1
    assert system.plant.snapshot()["late_pushes"] == 1 and k > 10


def test_the_step_limit_holds_the_plant_until_its_push_is_in():
    """The plant steps past the limit only once the push it names is in; a malformed limit is refused and counted."""
    cfg, system = _system()
    plant, tool = system.plant, system.network.bus("tool")
    limit = tool.publisher(Keys(cfg.arm).plant_step_limit)
    limit.put(wire.encode_step_limit(wire.StepLimit(50, None)))
    system.network.pump()
    plant.bus.poll()
    assert not plant.held_at(50) and plant.held_at(51)
    limit.put(wire.encode_step_limit(wire.StepLimit(80, 60)))  # the push naming step 60 has not come
    system.network.pump()
    plant.bus.poll()
    assert plant.held_at(10)
    tool.publisher(Keys(cfg.arm).plant_wrench).put(
        wire.encode_wrench(wire.Wrench((1.0, 0.0, 0.0), (0.0, 0.0, 0.0), 60)), stamp=60
    )
    system.network.pump()
    plant.bus.poll()
    assert not plant.held_at(80) and plant.held_at(81)
    limit.put(wire.encode_step_limit(wire.StepLimit(None)))
    limit.put(b"\xc1")  # refused, counted, the limit as it was
    system.network.pump()
    plant.bus.poll()
    assert not plant.held_at(10**6) and plant.rejections.snapshot()["rejected"] == {Keys(cfg.arm).plant_step_limit: 1}


def test_a_set_request_applies_from_the_first_basis_after_the_step_it_names():
    """A set request applies from the first basis after the step it names; one naming a past step, from the next."""
    cfg, system = _system()
    system.run(5)
    orch = system.orchestrator
    at = 300
    reply = wire.decode_map(
        system.network.bus("tool")
        .query(Keys(cfg.arm).set_request, wire.encode_map({"decoupler": False, "at_k": at}))[0]
        .payload,
        "reply",
    )
    basis = next(k for k in range(at, at + cfg.schedule_period_steps + 1) if cfg.is_basis_step(k))
    assert reply["ok"] and reply["effective_k"] == basis + cfg.schedule_lead_steps
    decoupler_by_apply = {}
    while system.plant.k < reply["effective_k"] + cfg.schedule_period_steps:
        system.step()
        decoupler_by_apply[orch.rows[0].k_apply] = orch.rows[0].decoupler
    assert all(on for k, on in decoupler_by_apply.items() if k < reply["effective_k"])
    assert not any(on for k, on in decoupler_by_apply.items() if k >= reply["effective_k"])
    # naming a step whose rows are out: from the next rows, counted
    late = wire.decode_map(
        system.network.bus("tool")
        .query(Keys(cfg.arm).set_request, wire.encode_map({"decoupler": True, "at_k": 0}))[0]
        .payload,
        "reply",
    )
    assert late["effective_k"] == orch.rows[0].k_apply + cfg.schedule_period_steps and orch.late_sets == 1


def test_a_paced_client_sees_through_its_horizon_and_names_the_step_after_its_lead():
    """A paced client sees every state up to its horizon at once, and names for its push the horizon plus its lead."""
    cfg, system = _system()
    with SystemClient(system.network.bus("client"), cfg.arm, 3, cfg=cfg, step=system.step, paced=True) as client:
        state, _ = client.wait_pair(100, 5.0)
        assert state.k == client.horizon == 100
        assert max(p[0].k for p in client.pairs_since(0)) == 100
        assert client.wait_pair(40, 5.0)[0].k == 100  # at or before the horizon: at once, the horizon's
        client.set_wrench([2.0, 0.0, 0.0], [0.0, 0.0, 0.0])
        lead = pace_lead_steps(cfg)
        assert client.last_push_k == 100 + lead
        client.wait_pair(100 + lead + 5, 5.0)
        loaded = [p[0].k for p in client.pairs_since(0) if p[0].wrench[0] == 2.0]
        first_after = 100 + lead + 1  # the first state to show the push: the step after the first loaded one
        assert loaded[0] == -(-first_after // cfg.state_period_steps) * cfg.state_period_steps
    assert np.isfinite(system.sim.sense()[0]).all()
