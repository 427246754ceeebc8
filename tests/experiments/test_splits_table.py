"""`dic experiment splits`: its table and figure (its real-time measurement on real processes runs in
tests/integration/test_report_quick.py, which runs it for both splits as the report does)."""

import json

from dicontrol.experiments.splits import plot_splits, table


def _realtime(agent_cpu_ms: float) -> dict:
    cpu = {"router": 30.0, "orchestrator": 20.0, "plant": 250.0, "agent0": agent_cpu_ms, "agent1": agent_cpu_ms}
    return {
        "late_share": 0.001,
        "late_commands": [1, 1],
        "command_periods": [1000, 1000],
        "sim_over_wall": 1.0,
        "plant_ticks_missed": 3,
        "cpu_ms_per_sim_s": cpu,
        "cpu_ms_per_sim_s_total": sum(cpu.values()),
        "cpu_ms_per_sim_s_agent_mean": agent_cpu_ms,
    }


def test_the_table_and_the_figure_show_both_splits(tmp_path):
    """One row per measurement and a column per split, '-' for what was not measured; the figure renders."""
    splits = {
        split: {
            "static_error_vs_desired": 0.001,
            "step_rms_relative": 0.02,
            "step_passed": True,
            "delay_margin": {
                link: {"predicted_s": 0.05, "measured_s": 0.05, "relative_difference": 0.0}
                for link in ("angle", "local")
            },
            "realtime": _realtime(cpu),
        }
        for split, cpu in (("agent", 200.0), ("drive", 90.0))
    }
    result = {"robot": "planar2r", "splits": splits}
    text = table(result)
    assert "`--pd-loop agent` | `--pd-loop drive`" in text and text.count("\n") == 10
    assert "| step response, RMS against eq. 24, second-order peer extrapolation | - | - |" in text  # not measured
    assert "| real time: CPU per simulated second, plant / one agent (mean) | 250 / 200 ms | 250 / 90 ms |" in text
    plot_splits(json.loads(json.dumps(result)), tmp_path / "splits.png")
    assert (tmp_path / "splits.png").stat().st_size > 10_000
