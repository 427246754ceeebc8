"""Faults on the in-memory bus with the real parts: an agent lost and started again, a plant started again.

The loop below plays a real-time tick without a clock: the plant senses, every live agent
computes from its newest sensing, the plant integrates with whatever commands it has (a dead
agent's last one held), as plant/drivers.run_realtime does on the wall clock. The same faults on
real processes are in tests/integration/test_faults_realtime.py.
"""

import math

import numpy as np
import pytest

from dicontrol.bus.memory_bus import MemoryNetwork
from dicontrol.protocol.part_stats import AgentStats, BrakeEvent, PeerTermsEvent, ReleaseEvent, stats_to_map
from dicontrol.protocol.wire import Wrench, encode_map, encode_wrench
from joint_agent.agent_part import AgentPart
from orchestrator.orchestrator_part import Orchestrator
from orchestrator.resolve import resolve_config
from plant.drivers import resume_if_running
from plant.plant_part import PlantPart


class _Arm:
    def __init__(self, cfg, wrench=None):
        self.cfg = cfg
        self.net = MemoryNetwork()
        self.orchestrator = Orchestrator(self.net.bus("orchestrator"), cfg)
        self.plant = PlantPart(self.net.bus("plant"), cfg)
        self.agents = {}
        for i in range(len(cfg.q0)):
            self.start_agent(i)
        self.net.pump()
        if wrench is not None:
            self.net.bus("client").publisher(self.plant.keys.plant_wrench).put(encode_wrench(wrench))
        self.tips = []

    def start_agent(self, i):
        agent = AgentPart(self.net.bus(f"agent{i}"), self.cfg, i)
        agent.announce()
        agent.fetch_rows()
        self.agents[i] = agent

    def kill_agent(self, i):
        self.agents.pop(i).close()  # its token vanishes, it sends nothing more

    def tick(self):
        self.plant.publish_sensing()
        self.net.pump()
        for agent in self.agents.values():
            agent.step_realtime()
        self.net.pump()
        self.plant.integrate()
        self.tips.append(self.plant.sim.ee_pose()[0].copy())


def _run(arm, steps, kill_at, restart_at, joint=1):
    for k in range(steps):
        if k == kill_at:
            arm.kill_agent(joint)
        if k == restart_at:
            arm.start_agent(joint)
        arm.tick()
    return np.array(arm.tips)


def test_a_lost_agent_is_dropped_by_its_peers_braked_by_the_plant_and_taken_back_on_rejoin():
    """A lost agent is dropped by its peers and braked by the plant, then taken back on rejoin; the arm stays put."""
    cfg = resolve_config("planar3r")
    arm = _Arm(cfg)
    kill, rejoin = 1500, 2500
    tips = _run(arm, 3500, kill, rejoin)
    assert np.isfinite(tips).all()
    # peers: terms dropped at the first step after the token vanished, taken back once it sends again
    for j in (0, 2):
        events = [(e.event, e.step, e.reason) for e in arm.agents[j].events if isinstance(e, PeerTermsEvent)]
        assert events == [("dropped", kill, "token"), ("restored", rejoin + 1, "token")]
        assert arm.agents[j].core.dropped_peer_steps[1] == rejoin + 1 - kill
    # plant: the dead joint's command held for the timeout, then every brake; released after the rejoin
    timeout, release = cfg.cmd_timeout_steps, cfg.brake_release_steps
    brakes = [(e.event, e.step) for e in arm.plant.events if isinstance(e, BrakeEvent | ReleaseEvent)]
    assert brakes == [("brake", kill + timeout), ("release", rejoin + release - 1)]
    assert arm.plant.lost_brake is None and not arm.plant.braked
    # under gravity alone the arm hardly moves: the held command and then the brakes hold it
    excursion = np.max(np.linalg.norm(tips[kill:] - tips[kill - 1], axis=1))
    assert excursion < 1e-3, f"tip moved {excursion * 1e3:.3f} mm"


def test_under_a_wrench_the_arm_is_back_at_its_stiffness_within_two_seconds_of_the_rejoin():
    """5 N on the tip: the displaced equilibrium K^-1 F is left while the agent is lost (its peers drop its
    terms, then the brakes hold) and reached again once it is back."""
    cfg = resolve_config("planar3r")
    arm = _Arm(cfg, Wrench((5.0, 0.0, 0.0), (0.0, 0.0, 0.0)))
    kill, rejoin = 1500, 2500
    tips = _run(arm, rejoin + 2000 + 1, kill, rejoin)
    assert np.isfinite(tips).all()
    before = tips[kill - 1]
    static = np.linalg.norm(before - tips[0])
    assert static == pytest.approx(5.0 / cfg.stiffness[0], rel=0.05)  # 12.5 mm: the stiffness before the fault
    after = np.linalg.norm(tips[rejoin + 2000] - before)
    assert after < 0.02 * static, f"{after * 1e3:.3f} mm from the pre-fault equilibrium 2 s after the rejoin"


def test_nothing_winds_up_while_braked():
    """While the brakes hold, the live agents' torque-loop integrals stay at zero."""
    cfg = resolve_config("planar3r")
    arm = _Arm(cfg)
    kill = 500
    _run(arm, kill + cfg.cmd_timeout_steps + 50, kill, restart_at=-1)
    assert arm.plant.braked
    for j in (0, 2):
        core = arm.agents[j].core
        assert core.braked_steps == 49 and core.integral == 0.0


def test_a_plant_started_while_agents_run_resumes_at_their_step_and_posture_braked():
    """A plant started while agents run resumes after their newest step at their posture, braked until they command."""
    cfg = resolve_config("planar3r")
    arm = _Arm(cfg)
    _run(arm, 700, kill_at=-1, restart_at=-1)
    q_before = arm.plant.sim.data.qpos.copy()
    newest = max(a.core.last_sense.k for a in arm.agents.values())
    arm.plant.close()  # the plant dies
    arm.plant = PlantPart(arm.net.bus("plant2"), cfg)
    k = resume_if_running(arm.plant)
    assert k == newest + 1 and arm.plant.k == k and arm.plant.braked
    assert arm.plant.sim.data.qpos == pytest.approx(q_before, abs=1e-3)
    arm.net.pump()
    for _ in range(cfg.brake_release_steps + 10):
        arm.tick()
    assert not arm.plant.braked
    assert [e.event for e in arm.plant.events if isinstance(e, BrakeEvent | ReleaseEvent)] == ["brake", "release"]
    assert all(a.steps > 700 for a in arm.agents.values())  # the agents followed it without a restart
    tip_moved = np.linalg.norm(arm.tips[-1] - arm.tips[699])
    assert tip_moved < 1e-3


def test_a_fresh_plant_does_not_resume_and_bad_agent_answers_are_rejected():
    """A plant with no agent running starts at step 0 unbraked, and rejects agents' bad answers instead of resuming."""
    cfg = resolve_config("planar3r")
    net = MemoryNetwork()
    plant = PlantPart(net.bus("plant"), cfg)
    assert resume_if_running(plant, timeout_s=0.3) is None and plant.k == 0 and not plant.braked
    fake = net.bus("fake")
    for i in range(3):
        fake.declare_token(plant.keys.alive(f"agent{i}"))  # only agents whose token is up are asked

    def answer(joint: int, newest_step: int, newest_q: float) -> bytes:  # an agent's whole statistics, but these
        stats = AgentStats(f"agent{joint}", 0, 0, 0, 0, 10, 0, newest_step=newest_step, newest_q=newest_q)
        return encode_map(stats_to_map(stats))

    fake.serve(plant.keys.stats("agent0"), lambda key, _: [(key, answer(0, -5, 0.1))])  # a step before the first
    fake.serve(plant.keys.stats("agent1"), lambda key, _: [(key, answer(1, 9, math.nan))])  # an angle not finite
    fake.serve(plant.keys.stats("agent2"), lambda key, _: [(key, b"\xc1")])  # not msgpack
    assert resume_if_running(plant) is None and plant.k == 0
    assert sum(plant.rejections.snapshot()["rejected"].values()) == 3


@pytest.mark.parametrize("rule", ["cmd:delay=2ms", "cmd:delay=2ms,jitter=1ms"])
def test_commands_that_all_come_late_are_not_lost(rule):
    """Every command a step or two late (a delayed link): the plant does not brake. The timeout counts a
    command's age beyond the delay the impairments put on the links, not a run of late steps."""
    from dicontrol.config.impairments import parse_rule
    from dicontrol.launch.in_process import InProcessSystem

    cfg = resolve_config("planar3r", impairments=(parse_rule(rule).to_dict(),), seed=3)
    system = InProcessSystem(cfg)
    system.run(cfg.cmd_timeout_steps + 300)
    plant = system.plant
    assert plant.safe_stop is None and plant.lost_brake is None and plant.braked_steps == 0
    assert min(plant.late_commands) > cfg.cmd_timeout_steps  # late all along: the old rule would have braked


def test_a_peer_whose_own_sensing_is_delayed_is_not_stale():
    """Angles sent on schedule carry an older sensing step when the sender's sensing link is delayed:
    freshness counts from the step they were sent at."""
    from dicontrol.protocol.wire import Angle, Sense
    from joint_agent.agent_core import AgentCore

    cfg = resolve_config("planar3r")
    core = AgentCore(cfg, 0, lambda q: 0.0, 80.0)
    core.offer_row(next(r for r in Orchestrator(MemoryNetwork().bus("o"), cfg).rows if r.joint == 0))
    delay = 2 * core.peer_timeout_steps  # the peers' sensing lags by twice the timeout
    R = cfg.decoupler_period_steps
    for k in range(4 * core.peer_timeout_steps):
        if k % R == 0:
            for j in (1, 2):
                core.offer_angle(j, Angle(max(0, k - delay), 0.0, cfg.q0[j], 0.0, 0.0), sent_step=k)
        core.step(Sense(k, k * cfg.dt, cfg.q0[0], 0.0, 0.0))
    assert core.dropped == {} and not any(core.dropped_peer_steps.values())


def test_the_schedule_goes_on_after_an_outage_longer_than_the_partial_bases_kept():
    """An agent down for 70 schedule periods leaves 70 partial basis steps, beyond the 64 the orchestrator
    keeps; once it is back, rows are distributed again (the stale partial ones are the ones given up)."""
    from orchestrator.orchestrator_part import MAX_PENDING_BASES

    cfg = resolve_config("planar3r")
    arm = _Arm(cfg)
    S = cfg.schedule_period_steps
    kill, rejoin = 500, 500 + (MAX_PENDING_BASES + 6) * S
    for k in range(rejoin):
        if k == kill:
            arm.kill_agent(1)
        arm.tick()
    o = arm.orchestrator
    assert o.evicted_bases >= 6 and len(o.samples) == MAX_PENDING_BASES
    distributed = o.distributions
    arm.start_agent(1)
    for _ in range(10 * S):
        arm.tick()
    assert o.distributions >= distributed + 5, (o.distributions, distributed)
    assert o.rows[0].k_apply > rejoin


def test_a_second_plant_and_a_second_orchestrator_are_refused_and_counted():
    """In one process: another session (a bus of its own) echoes the plant's sensing of joint 0 and the
    orchestrator's rows for it, valid and in time. Agent 0 refuses every echo as a second plant's or a second
    orchestrator's, counts them in its statistics, and follows its own; the trajectory is the one without the
    echoes, bit for bit. When the plant's token vanishes, the lock is released."""
    from dicontrol.launch.in_process import InProcessSystem
    from dicontrol.protocol.keys import Keys

    cfg = resolve_config("planar2r")
    clean, echoed = InProcessSystem(cfg), InProcessSystem(cfg)
    keys = Keys(cfg.arm)
    second = echoed.network.bus("second")
    pub_sense, pub_gains = second.publisher(keys.sense(0)), second.publisher(keys.gains(0))
    second.subscribe(keys.sense(0), lambda m: pub_sense.put(m.payload, m.stamp) if m.source != second.source else None)
    second.subscribe(keys.gains(0), lambda m: pub_gains.put(m.payload, m.stamp) if m.source != second.source else None)
    clean.run(400)
    echoed.run(400)
    assert clean.sim.data.qpos.tolist() == echoed.sim.data.qpos.tolist()
    stats = echoed.agents[0].stats()
    assert stats.second_senders["plant"] >= 399 and stats.second_senders["orchestrator"] >= 4, stats.second_senders
    assert stats.plant_source == echoed.plant.bus.source and stats.plant_source != second.source
    assert "from a second plant" in stats.last_reason[keys.sense(0)]
    assert stats_to_map(stats)["second_senders"] == dict(stats.second_senders)
    # the plant's token vanishing, heard through the agent's own watch: a late sensing of the plant that left is
    # refused, the next plant's is followed
    agent = echoed.agents[0]
    plant_source = agent.plant_lock.source
    agent._on_alive(keys.alive("plant"), False, 0.0)
    assert agent.plant_lock.check(plant_source) == f"from the plant that left (session {plant_source})"
    assert agent.plant_lock.check(second.source) is None and agent.plant_lock.source == second.source
