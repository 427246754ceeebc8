"""The real parts on the in-memory bus: impaired lockstep runs are reproducible and behave as specified."""

import numpy as np

from dicontrol.config.impairments import parse_rule
from dicontrol.launch.in_process import InProcessSystem
from orchestrator.resolve import resolve_config


def _run(steps=400, impair=(), seed=0, **overrides):
    cfg = resolve_config(
        "planar3r",
        q_start=(0.6, -1.3, 0.5),
        impairments=tuple(parse_rule(s).to_dict() for s in impair),
        seed=seed,
        **overrides,
    )
    system = InProcessSystem(cfg)
    rows = []
    for _ in range(steps):
        q, dq, tau = system.sim.sense()
        rows.append(np.concatenate([q, dq, tau]))
        system.step()
    return system, np.array(rows)


TYPICAL = ("angle:delay=10ms,jitter=5ms,loss=5%",)


def test_impaired_runs_are_identical_for_one_seed_and_differ_from_others():
    """Same seed, same bits; another seed or no impairment, another trajectory; no step ever stalls."""
    a_sys, a = _run(impair=TYPICAL, seed=1)
    _, b = _run(impair=TYPICAL, seed=1)
    _, c = _run(impair=TYPICAL, seed=2)
    _, clean = _run()
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c) and not np.array_equal(a, clean)
    links = a_sys.agents[0].bus.counters()
    assert set(links) == {"angle/1/0", "angle/2/0"}
    # every sample is delivered or dropped, but for the last few still in flight
    assert all(
        c["dropped"] > 0 and 0 <= c["sent"] + c["duplicated"] - c["delivered"] - c["dropped"] <= 3
        for c in links.values()
    )
    assert a_sys.agents[0].core.stale_peer_steps > 0


def test_a_delayed_command_is_applied_that_many_steps_later():
    """cmd:1:delay=3ms: at step k the plant applies joint 1's command of step k - 3; every step counts late."""
    system, _ = _run(steps=60, impair=("cmd:1:delay=3ms",))
    applied = []
    for _ in range(5):
        k = system.plant.k
        system.step()
        applied.append((k, system.plant.u_step[1], system.plant.u_step[0]))
    assert applied == [(k, k - 3, k) for k in range(60, 65)]
    assert system.plant.late_commands == [0, 65, 0]


def test_lost_sensing_is_answered_with_the_held_command_and_counted():
    """sense:0:loss=20%: agent 0 holds its command on the steps whose sensing was lost; the others never."""
    system, traj = _run(steps=300, impair=("sense:0:loss=20%",), seed=5)
    a0, a1 = system.agents[0], system.agents[1]
    assert 30 < a0.held_commands < 90 and a1.held_commands == 0
    assert a0.steps + a0.held_commands == 300
    assert np.isfinite(traj).all()


def test_an_impaired_run_draws_the_same_fates_under_any_arm_id():
    """The impairments are seeded from (seed, link, src, dst) alone: --arm other gives the same run bit for bit,
    and another seed does not."""
    _, same = _run(steps=300, impair=TYPICAL, seed=11)
    _, other_arm = _run(steps=300, impair=TYPICAL, seed=11, arm="other")
    _, other_seed = _run(steps=300, impair=TYPICAL, seed=12)
    assert np.array_equal(same, other_arm)
    assert not np.array_equal(same, other_seed)


def test_agents_publish_their_angle_at_the_decoupler_rate_stamped_with_the_step():
    """Every agent's angle goes out at k = 0, 10, 20 (100 Hz at 1 kHz), stamped with its step, and not in between."""
    cfg = resolve_config("planar3r")
    system = InProcessSystem(cfg)
    seen = []
    system.network.bus("observer").subscribe("dic/arm/joint/*/angle", lambda m: seen.append((m.key, m.stamp)))
    system.run(25)
    system.network.pump()
    for i in range(3):
        assert [s for key, s in seen if key == f"dic/arm/joint/{i}/angle"] == [0, 10, 20]


def test_agents_send_the_orchestrator_their_angle_of_basis_steps_only():
    """A 10 Hz schedule with rows computed half a period ahead: basis steps 50, 150, 250 (of 100-step periods).

    Only those reach the orchestrator's key, and it schedules from every one of them."""
    cfg = resolve_config("planar3r")
    assert (cfg.schedule_rate_hz, cfg.rate_hz) == (10.0, 1000.0)
    system = InProcessSystem(cfg)
    seen = []
    system.network.bus("observer").subscribe("dic/arm/joint/*/basis_angle", lambda m: seen.append((m.key, m.stamp)))
    distributed = system.orchestrator.distributions
    system.run(260)
    system.network.pump()
    for i in range(3):
        assert [s for key, s in seen if key == f"dic/arm/joint/{i}/basis_angle"] == [50, 150, 250]
    assert system.orchestrator.distributions == distributed + 3
    assert not system.orchestrator.rejections.counts


def test_the_orchestrator_refuses_a_basis_angle_of_another_step():
    """An angle stamped with a step that is not a basis step is refused with the reason and counted."""
    from dicontrol.protocol.wire import Angle, encode_angle

    system = InProcessSystem(resolve_config("planar3r"))
    key = system.orchestrator.keys.basis_angle(1)
    system.network.bus("forger").publisher(key).put(encode_angle(Angle(60, 0.06, 0.1, 0.0, 0.0)), stamp=60)
    system.network.pump()
    assert system.orchestrator.rejections.counts[key] == 1
    assert "step 60 is not a basis step" in system.orchestrator.rejections.last_reason[key]


def test_agents_report_the_age_of_their_peer_data():
    """With 20 ms on the peer links and a sample every 10 ms, the data in use is 20 to 29 ms old."""
    system, _ = _run(steps=300, impair=("angle:delay=20ms",))
    for agent in system.agents:
        ages = agent.snapshot()["peer_age_ms"]
        assert len(ages) == 2 and all(20.0 <= a < 30.0 for a in ages.values())


def test_late_and_lost_gain_rows_neither_stall_nor_break_the_run():
    """gains delayed past the schedule's lead and sometimes lost: rows apply when they come, nothing waits."""
    system, traj = _run(steps=600, impair=("gains:delay=80ms,loss=30%",), seed=2)
    assert np.isfinite(traj).all()
    rows = [a.core.row for a in system.agents]
    assert all(r is not None and r.version > 1 for r in rows)  # later rows did arrive and apply
    counts = [a.bus.counters()[f"gains/{a.joint}/*"] for a in system.agents]  # 3 agents, about 7 rows each
    assert sum(c["dropped"] for c in counts) > 0 and sum(c["delivered"] for c in counts) > 0
