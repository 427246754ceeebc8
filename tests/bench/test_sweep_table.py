"""The sweep's summary and table: medians over runs, and a system whose arm made a safe stop marked as a braked
arm, so that its rates are not read as the loop's."""

from dicontrol.bench.sweep import summarize, table


def _run(robot, rate, stop=None):
    return {"robot": robot, "joints": 14, "steps_per_s": rate, "step_p50_us": 1e6 / rate, "safe_stop": stop}


def test_a_system_that_safe_stopped_is_marked_in_the_table():
    """chain14 stopped in one of two runs: its row says so with the first step; chain2's does not."""
    runs = [
        _run("chain2", 1000.0),
        _run("chain2", 1200.0),
        _run("chain14", 300.0),
        _run("chain14", 320.0, {"step": 561}),
    ]
    summary = summarize(runs)
    assert summary[0]["steps_per_s"]["median"] == 1100.0 and "safe_stops" not in summary[0]
    assert summary[1]["safe_stops"] == {"runs": 1, "first_step": 561}
    text = table({"mode": "lockstep", "summary": summary})
    assert "| chain14 (SAFE STOP in 1 of 2 runs, from step 561: a braked arm) | 14 |" in text
    assert "| chain2 | 14 |" in text
