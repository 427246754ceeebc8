"""A faster decoupler brings the arm closer to eq. 24 (reduced: planar2r, two rates, in process)."""

import pytest

from dicontrol.experiments.decoupler_rate import run_decoupler_rate
from dicontrol.experiments.harness import in_process_runs
from orchestrator.resolve import resolve_config


@pytest.mark.integration
def test_faster_decoupler_follows_eq24_more_closely(tmp_path):
    """With the paper's held decoupler, 1 kHz is closer to eq. 24 than 50 Hz.

    At 50 Hz extrapolating the peers' data (second order) brings it closer; with that
    hold the rate hardly matters any more (both at the ~1.1 % floor, within run-to-run
    noise on planar2r), so no order is asserted between its two rates.
    """
    cfg = resolve_config("planar2r")
    with in_process_runs():  # the sweep's logic: the parts in this process, as `--in-process` runs them
        held = run_decoupler_rate(cfg, tmp_path / "held", rates_hz=(50.0, 1000.0), holds=("zero",))
        extrapolated = run_decoupler_rate(cfg, tmp_path / "extrapolated", rates_hz=(50.0,), holds=("second",))
    err = {
        (r["decoupler_rate_hz"], r["peer_hold"]): r["rms_error_relative"]["x"]
        for r in held["rows"] + extrapolated["rows"]
    }
    assert err[(1000.0, "zero")] < err[(50.0, "zero")]
    assert err[(50.0, "second")] < err[(50.0, "zero")]
    assert (tmp_path / "held" / "decoupler_rate.png").stat().st_size > 10_000
