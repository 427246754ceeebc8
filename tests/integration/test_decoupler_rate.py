"""A faster decoupler brings the distributed arm closer to eq. 24 (reduced: planar2r, two rates)."""

import pytest

from orchestrator.experiments.decoupler_rate import run_decoupler_rate
from orchestrator.resolve import resolve_config


@pytest.mark.integration
def test_faster_decoupler_follows_eq24_more_closely(tmp_path):
    """At 1 kHz the RMS difference from eq. 24 is below that at 50 Hz, held or extrapolated.

    And at 50 Hz extrapolating the peers' data (second order) brings it closer.
    """
    result = run_decoupler_rate(resolve_config("planar2r"), tmp_path, rates_hz=(50.0, 1000.0),
                                holds=("zero", "second"))
    err = {(r["decoupler_rate_hz"], r["peer_hold"]): r["rms_error_relative"]["x"] for r in result["rows"]}
    for hold in ("zero", "second"):
        assert err[(1000.0, hold)] < err[(50.0, hold)]
    assert err[(50.0, "second")] < err[(50.0, "zero")]
    assert (tmp_path / "decoupler_rate.png").stat().st_size > 10_000
