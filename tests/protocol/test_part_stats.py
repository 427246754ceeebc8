"""A part's statistics on the wire: what each real part serves decodes to its typed statistics and back, and a
malformed or foreign reply is refused with the field that is wrong."""

import math

import pytest

from dicontrol.common.errors import WireError
from dicontrol.config.impairments import parse_rule
from dicontrol.launch.in_process import InProcessSystem
from dicontrol.launch.run_summary import summarize
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.part_stats import (
    AgentStats,
    AgentTokenEvent,
    BrakeEvent,
    LinkCounts,
    OrchestratorStats,
    PlantStats,
    ReleaseEvent,
    decode_stats,
    encode_stats,
    late_share_of,
    stats_from_map,
    stats_to_map,
)
from orchestrator.resolve import resolve_config


@pytest.fixture(scope="module")
def system():
    cfg = resolve_config("planar2r", impairments=(parse_rule("angle:delay=5ms,loss=10%").to_dict(),), seed=3)
    system = InProcessSystem(cfg)
    system.run(300)
    return system


def test_every_part_serves_statistics_that_decode_to_its_type_and_back(system):
    """Over the in-memory bus, `stats/**` answers for the plant, the orchestrator and each agent; each answer
    decodes to its part's dataclass, whose wire map is the part's own snapshot, field for field."""
    replies = system.network.bus("viewer").query(Keys(system.cfg.arm).stats_all, timeout_s=0.5)
    stats = {r.key.split("/")[-1]: decode_stats(r.key.split("/")[-1], r.payload) for r in replies}
    assert set(stats) == {"plant", "orchestrator", "agent0", "agent1"}
    plant, orch, agent = stats["plant"], stats["orchestrator"], stats["agent1"]
    assert isinstance(plant, PlantStats) and isinstance(orch, OrchestratorStats) and isinstance(agent, AgentStats)
    assert plant.k == system.sim.k and plant.pd_loop == "agent" and len(plant.command_periods) == 2
    assert orch.desired.stiffness == system.cfg.stiffness and orch.distributions > 0
    # the impaired peer link's counters, typed
    assert set(agent.links) == {"angle/0/1"} and isinstance(agent.links["angle/0/1"], LinkCounts)
    assert agent.links["angle/0/1"].dropped > 0
    for part, s in stats.items():
        assert stats_from_map(part, stats_to_map(s)) == s and decode_stats(part, encode_stats(s)) == s
    assert stats_to_map(system.plant.stats()) == system.plant.snapshot()


def test_a_malformed_or_foreign_answer_is_refused_naming_the_field(system):
    """A missing field, a field of the wrong type, a nested one, or statistics of another part: WireError with
    the reason; what a driver adds beside the fields is kept in ``extra``, unchecked."""
    good = system.plant.snapshot()
    with pytest.raises(WireError, match=r"stats has no 'k'"):
        stats_from_map("plant", {key: v for key, v in good.items() if key != "k"})
    with pytest.raises(WireError, match=r"stats.late_commands\[1\] must be an integer"):
        stats_from_map("plant", {**good, "late_commands": [0, "3"]})
    with pytest.raises(WireError, match=r"stats.safe_stop.velocity_rad_s must be a number"):
        stats_from_map(
            "plant", {**good, "safe_stop": {"step": 1, "joint": 0, "velocity_rad_s": None, "limit_rad_s": 3}}
        )
    with pytest.raises(WireError, match="statistics of 'plant' where 'agent0'"):
        stats_from_map("agent0", {**system.agents[0].snapshot(), "part": "plant"})
    with pytest.raises(WireError, match="not a part with statistics"):
        stats_from_map("router", good)
    with pytest.raises(WireError, match="not valid msgpack"):
        decode_stats("plant", b"\xc1")
    assert stats_from_map("plant", {**good, "zenoh_runtime": {"threads": 3}}).extra["zenoh_runtime"] == {"threads": 3}
    # the driver's loop timing is typed: a malformed one refuses the statistics, naming its field
    with pytest.raises(WireError, match=r"stats.loop has no 'period_us'"):
        stats_from_map("plant", {**good, "loop": {"iterations": 3}})
    # a safe stop on a NaN velocity (a diverged simulation) is still readable: statistics say what happened
    nan_stop = {"step": 7, "joint": 1, "velocity_rad_s": float("nan"), "limit_rad_s": 3.0}
    assert math.isnan(stats_from_map("plant", {**good, "safe_stop": nan_stop}).safe_stop.velocity_rad_s)


def test_the_run_summary_reads_typed_statistics_and_names_a_malformed_part(system):
    """`dic up`'s closing lines from the parts' final maps: the plant's late share as the typed statistics give it,
    and a line naming a part whose map is malformed instead of a crash."""
    plant = system.plant.stats()
    maps = {"plant": stats_to_map(plant), "orchestrator": {"part": "orchestrator"}, "up": {"restarts": {}}}
    lines = summarize(maps)
    share = late_share_of(plant.late_commands, plant.command_periods)
    assert plant.late_share == share
    assert lines[0].startswith("orchestrator: its final statistics are malformed (stats has no 'version')")
    assert any(line.startswith(f"plant: {plant.steps} steps") for line in lines)


def test_events_are_typed_by_their_tag_and_an_unknown_or_malformed_event_is_refused(system):
    """The agents' token events the plant saw come back as AgentTokenEvent, and a brake and its release as
    BrakeEvent and ReleaseEvent, tagged ``event`` on the wire and back; an unknown tag, or a brake without its
    joints, refuses the statistics with the event named."""
    good = system.plant.snapshot()
    tokens = decode_stats("plant", encode_stats(system.plant.stats())).events
    assert sorted(e.joint for e in tokens if isinstance(e, AgentTokenEvent) and e.alive) == [0, 1]
    brake = {"event": "brake", "reason": "lost command", "step": 40, "joints": [1], "monotonic_s": 2.0}
    release = {"event": "release", "step": 90, "held_steps": 50, "monotonic_s": 2.5}
    plant = stats_from_map("plant", {**good, "events": [*good["events"], brake, release]})
    assert plant.events[-2:] == (BrakeEvent("lost command", 40, (1,), 2.0), ReleaseEvent(90, 50, 2.5))
    assert stats_to_map(plant)["events"][-2:] == [brake, release]
    with pytest.raises(
        WireError, match=r"stats.events\[0\].event must be one of \['agent_token', 'brake', 'release'\]"
    ):
        stats_from_map("plant", {**good, "events": [{"event": "explode", "step": 1}]})
    with pytest.raises(WireError, match=r"stats.events\[0\] has no 'joints'"):
        stats_from_map("plant", {**good, "events": [{k: v for k, v in brake.items() if k != "joints"}]})
    with pytest.raises(ValueError, match="must be one of"):
        BrakeEvent("start", 0, (0,), 1.0, event="release")
    lines = summarize({"plant": stats_to_map(plant)})
    assert any("brake at step 40 (lost command, joints [1]), release at step 90" in line for line in lines), lines
