"""Gain scheduling along a motion (reduced: planar2r, a 2 s line, in process)."""

from dataclasses import replace

import pytest

from dicontrol.experiments.harness import in_process_runs
from dicontrol.experiments.path_following import run_path
from orchestrator.resolve import resolve_config


@pytest.mark.integration
def test_rescheduled_stiffness_holds_along_a_line(tmp_path):
    """With the decoupler K_x holds along the path (mean 10 %); without it follows the PD-only prediction (5 %).

    On the drives (--pd-loop drive): the set-point moves at the equilibrium's velocity between commands."""
    cfg = replace(resolve_config("planar2r", pd_loop="drive"), path_period_s=2.0, path_start_s=1.5)
    with in_process_runs():  # the rescheduling's logic; the distributed rows are the bit-for-bit tests'
        result = run_path(cfg, tmp_path, shape="line")
    assert result["samples"] > 300
    assert result["tracking_max_m"] < 0.01  # with velocity feed-forward it follows a 5 cm line within 1 cm
    assert result["with_decoupler_K_x_rel_error"]["mean"] < 0.10
    assert result["without_decoupler_vs_prediction_rel_error"]["mean"] < 0.05
    assert result["without_decoupler_K_x_range"][0] > 1.2 * cfg.stiffness[0]  # and far from K_x
    assert (tmp_path / "path.png").stat().st_size > 10_000
