"""`dic experiment splits`: its real-time measurement on real processes, and its table and figure."""

import json

import pytest

from dicontrol.experiments.splits import plot_splits, realtime_cost, table
from orchestrator.resolve import resolve_config


@pytest.mark.integration
def test_the_real_time_cost_of_each_split_is_measured_per_part(tmp_path):
    """planar2r for 3 s of wall time with each split: simulated time keeps wall time, every part's CPU per
    simulated second is read from /proc, and the drive split's agents use less of it than the agent split's
    (they compute once a period instead of every step); the table and the figure render both."""
    splits = {}
    for split in ("agent", "drive"):
        rt = realtime_cost(resolve_config("planar2r", pd_loop=split), tmp_path / split, seconds=3.0)
        assert rt["sim_over_wall"] == pytest.approx(1.0, abs=0.05)
        assert set(rt["cpu_ms_per_sim_s"]) == {"router", "orchestrator", "plant", "agent0", "agent1"}
        assert all(v is not None and v > 0 for v in rt["cpu_ms_per_sim_s"].values())
        assert rt["late_share"] is not None and sum(rt["command_periods"]) > 0
        splits[split] = {
            "static_error_vs_desired": 0.001,
            "step_rms_relative": 0.02,
            "step_passed": True,
            "delay_margin": {
                link: {"predicted_s": 0.05, "measured_s": 0.05, "relative_difference": 0.0}
                for link in ("angle", "local")
            },
            "realtime": rt,
        }
    assert (
        splits["drive"]["realtime"]["cpu_ms_per_sim_s_agent_mean"]
        < splits["agent"]["realtime"]["cpu_ms_per_sim_s_agent_mean"]
    )
    result = {"robot": "planar2r", "splits": splits}
    text = table(result)
    assert "`--pd-loop agent` | `--pd-loop drive`" in text and text.count("\n") == 10
    assert "| step response, RMS against eq. 24, second-order peer extrapolation | - | - |" in text  # not measured
    plot_splits(json.loads(json.dumps(result)), tmp_path / "splits.png")
    assert (tmp_path / "splits.png").stat().st_size > 10_000
