"""Loop statistics: percentiles over a window, the worst period and compute time over the whole run."""

from dicontrol.runtime.loop_stats import WINDOW, LoopStats


def test_the_run_max_remembers_what_the_window_forgot():
    """A stall the window has dropped still sets the run's worst period and compute time, and counts as a miss."""
    stats = LoopStats(period_s=1e-3)
    t = 0.0
    stats.record(t, 1e-4)
    t += 0.050  # one 50 ms stall at the start, computing for 2 ms
    stats.record(t, 2e-3)
    for _ in range(WINDOW + 10):
        t += 1e-3
        stats.record(t, 1e-4)
    snap = stats.snapshot()
    assert snap["period_us"]["max"] < 1.5e3  # the window no longer holds the stall
    assert abs(snap["max_period_us_run"] - 50e3) < 1 and abs(snap["max_compute_us_run"] - 2e3) < 1e-6
    assert snap["deadline_misses"] == 1 and snap["iterations"] == WINDOW + 12 and snap["window"] == WINDOW
