"""An experiment under impairments is run beside the unimpaired one (reduced: planar2r step response)."""

import json

import pytest

from dicontrol.config.impairments import parse_rule
from dicontrol.experiments.harness import in_process_runs
from dicontrol.experiments.impaired import run_beside_unimpaired
from dicontrol.experiments.step_response import run_step_response
from orchestrator.resolve import resolve_config


@pytest.mark.integration
def test_impaired_step_response_is_written_beside_the_unimpaired_one(tmp_path):
    """Both runs are made, comparison.json holds both RMS figures and what the impaired links did."""
    cfg = resolve_config(
        "planar2r", pd_loop="drive", impairments=(parse_rule("angle:delay=30ms,loss=20%").to_dict(),), seed=3
    )
    with in_process_runs():  # the impairment layer is the same in one process; its Zenoh path: test_cli.py
        result = run_beside_unimpaired(run_step_response, cfg, tmp_path, window_s=1.0)
    comparison = json.loads((tmp_path / "comparison.json").read_text())
    assert comparison == result["beside_unimpaired"]
    clean, impaired = comparison["unimpaired"]["rms_error_relative"], comparison["impaired"]["rms_error_relative"]
    assert 0 < clean < impaired  # a 30 ms delay with losses on the peer links makes the step worse
    links = comparison["impaired_links"]
    assert links["agent0"]["angle/1/0"]["dropped"] > 0 and links["agent1"]["angle/0/1"]["dropped"] > 0
    for sub in ("unimpaired", "impaired"):
        assert (tmp_path / sub / "step_response.png").stat().st_size > 10_000
