"""The soak's memory analysis: flat, growing, and what it needs."""

import numpy as np
import pytest

from dicontrol.experiments.soak import FLAT_MB, memory_growth


def test_a_part_that_settles_is_flat():
    """Memory that grows at the start and then settles is flat: no rise in the second half and none over the run."""
    t = np.arange(0, 600, 5.0)
    rss = 130 + 3 * (1 - np.exp(-t / 20))  # grows at the start, then settles
    g = memory_growth(t, rss)
    assert g["second_half_rise_mb"] < 0.01 and abs(g["growth_over_run_mb"]) < 0.01
    assert g["first_mb"] == 130 and g["peak_mb"] == pytest.approx(133, abs=0.01)


def test_a_leak_of_one_float_per_step_is_not_flat():
    """The plant once appended a float per step forever: 32 bytes a step at 1 kHz, 1.9 MB a minute."""
    t = np.arange(0, 600, 5.0)
    rss = 150 + 32e-6 * 1000 * t
    g = memory_growth(t, rss)
    assert g["slope_mb_per_min"] == pytest.approx(1.92, rel=0.01)
    assert g["growth_over_run_mb"] == pytest.approx(1.92 * 595 / 60, rel=0.01)
    assert g["growth_over_run_mb"] > FLAT_MB


def test_too_few_samples_are_refused():
    """Fewer than 4 samples, or times and sizes of different lengths, are refused."""
    with pytest.raises(ValueError, match="at least 4 samples"):
        memory_growth(np.array([0.0, 1.0, 2.0]), np.array([1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="at least 4 samples"):
        memory_growth(np.arange(5.0), np.arange(4.0))


def test_one_jump_to_a_new_plateau_is_reported_but_is_no_slope():
    """Buffers that grow once after a stall (the panda soak: the router +112 MB in one sample) are not a leak."""
    t = np.arange(0, 600, 5.0)
    rss = 127 + np.where(t > 500, 112.0, 0.0) + 0.001 * np.sin(t)
    g = memory_growth(t, rss)
    assert g["second_half_rise_mb"] == pytest.approx(112, abs=0.01) and g["peak_mb"] > 238
    assert abs(g["growth_over_run_mb"]) < FLAT_MB
