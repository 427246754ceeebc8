"""The hop breakdown (dicontrol/bench/hops.py) on traces whose every time is known."""

import numpy as np
import pytest

from dicontrol.bench.hops import breakdown, table
from dicontrol.runtime.hop_trace import CODE, HopTrace


def _rows(events: list[tuple[str, int, int]]) -> np.ndarray:
    return np.array([(CODE[e], k, t) for e, k, t in events], dtype=np.int64)


def _traces(steps: int, period_ns: int = 1_000_000) -> tuple[np.ndarray, list[np.ndarray]]:
    """A plant and two agents: agent i woken 100 + 50 i us after the start, computing 30 + 10 i us."""
    plant, agents = [], [[], []]
    for k in range(steps):
        t0 = k * period_ns
        plant += [("sense_start", k, t0), ("sense_end", k, t0 + 80_000)]
        for i in range(2):
            wake = t0 + 100_000 + 50_000 * i
            agents[i] += [("sense_in", k, wake), ("cmd_out", k, wake + 30_000 + 10_000 * i)]
        last_out = t0 + 150_000 + 40_000
        plant += [
            ("cmd_wake", k, last_out + 5_000),
            ("cmd_wake", k, last_out + 20_000),
            ("cmds_in", k, last_out + 20_000),
            ("step_end", k, last_out + 60_000),
        ]
    return _rows(plant), [_rows(a) for a in agents]


def test_breakdown_gives_each_hop():
    """On traces of known times, each hop (publish, wakes, compute, return, integrate, bookkeeping) is timed exactly."""
    plant, agents = _traces(50)
    b = breakdown(plant, agents, skip=5)
    assert b["steps"] == 44  # 5..48: the last step has no successor to time the period against
    assert b["step_us"] == pytest.approx(1000.0)
    assert b["publish_us"] == pytest.approx(80.0)
    assert b["first_agent_wake_us"] == pytest.approx(100.0)
    assert [a["wake_us"] for a in b["agents"]] == pytest.approx([100.0, 150.0])
    assert [a["compute_us"] for a in b["agents"]] == pytest.approx([30.0, 40.0])
    assert b["last_command_out_us"] == pytest.approx(190.0)
    assert b["return_us"] == pytest.approx(20.0)
    assert b["integrate_us"] == pytest.approx(40.0)
    assert b["bookkeeping_us"] == pytest.approx(1000.0 - 250.0)
    assert b["plant_wakes_per_step"] == 2.0
    assert "190 us" in table(b)


def test_steps_missing_from_an_agent_are_left_out():
    """A step that one agent never traced is left out of the breakdown."""
    plant, agents = _traces(30)
    agents[1] = agents[1][agents[1][:, 1] != 10]  # agent 1 never traced step 10
    assert breakdown(plant, agents, skip=0)["steps"] == 28


def test_no_complete_step_is_an_error():
    """A breakdown with no complete step left after the skip raises an error saying so."""
    plant, agents = _traces(3)
    with pytest.raises(ValueError, match="no complete step"):
        breakdown(plant, agents, skip=100)


def test_trace_is_off_without_a_folder(tmp_path):
    """Without a folder a trace keeps and saves nothing; with one it saves its marks in order, times non-decreasing."""
    off = HopTrace("plant", None)
    off.mark("sense_start", 1)
    assert off.rows == [] and off.save() is None
    on = HopTrace("plant", tmp_path)
    on.mark("sense_start", 1)
    on.mark("step_end", 1)
    saved = np.load(on.save())
    assert saved.shape == (2, 3) and list(saved[:, 0]) == [CODE["sense_start"], CODE["step_end"]]
    assert saved[1, 2] >= saved[0, 2]


def _realtime_traces(steps: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """Real time at 1 kHz: publish 150 us after each tick; agent 0 puts 300 us after the publish, agent 1
    600 us after it but 1,000 us on every tenth step (late: the next tick is 850 us after the publish),
    and agent 1 never computes on step 5 (it took step 6's sensing first)."""
    plant, agents = [], [[], []]
    for k in range(steps):
        tick = k * 1_000_000
        plant += [
            ("cmds_in", k - 1, tick),
            ("step_end", k - 1, tick + 100_000),
            ("sense_start", k, tick + 150_000),
            ("sense_end", k, tick + 200_000),
        ]
        start = tick + 150_000
        agents[0] += [("sense_in", k, start + 200_000), ("cmd_out", k, start + 300_000)]
        if k != 5:
            slow = k % 10 == 0
            agents[1] += [
                ("sense_in", k, start + (700_000 if slow else 400_000)),
                ("cmd_out", k, start + (1_000_000 if slow else 600_000)),
            ]
    return _rows(plant), [_rows(a) for a in agents]


def test_realtime_breakdown_finds_the_late_commands_and_their_hop():
    """The real-time breakdown counts each agent's late and skipped steps and times the hops of the late ones."""
    from dicontrol.bench.hops import realtime_breakdown, realtime_table

    plant, agents = _realtime_traces(40)
    b = realtime_breakdown(plant, agents, skip=0)
    assert b["steps"] == 39  # step 39's tick is not in the trace
    assert b["budget_us"]["p50"] == pytest.approx(850.0)
    assert b["publish_us"]["p50"] == pytest.approx(50.0)
    a0, a1 = b["agents"]
    assert (a0["late"], a0["skipped"]) == (0, 0)
    assert a0["wake_us"]["p50"] == pytest.approx(200.0) and a0["round_us"]["p50"] == pytest.approx(300.0)
    assert (a1["late"], a1["skipped"]) == (4, 1)  # steps 0, 10, 20, 30; step 5 never computed
    assert a1["late_wake_us"] == pytest.approx(700.0) and a1["late_compute_us"] == pytest.approx(300.0)
    assert "10.26 %" in realtime_table(b)  # agent 1: 4 late of 39
