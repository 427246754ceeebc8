"""The cost curve's pure parts: the deliveries an agent takes a period, the fixed-plus-per-delivery model fitted on
every other point and checked on the rest, the largest N that held real time, and the table."""

import pytest

from dicontrol.bench.cost_curve import deliveries_per_period, fit_cost, held_real_time, table


def test_deliveries_per_period_count_the_peers_angles_and_the_own_sensing():
    """N - 1 peers' angles, and one sensing a period with the drives or R with the agent split."""
    assert deliveries_per_period(7, "drive") == 7
    assert deliveries_per_period(7, "agent", 10) == 16
    assert deliveries_per_period(1, "drive") == 1
    with pytest.raises(ValueError):
        deliveries_per_period(0)


def test_the_model_is_fitted_on_every_other_point_and_checked_on_the_others():
    """Points on an exact line give back its two numbers and no error on the held-out points; a point off the line
    among the held-out ones is reported with its relative error."""
    n = [2, 4, 6, 8, 10]
    d = [deliveries_per_period(k) for k in n]
    exact = fit_cost(n, d, [0.3 + 0.05 * x for x in d])
    assert exact.fixed_ms == pytest.approx(0.3) and exact.per_delivery_ms == pytest.approx(0.05)
    assert exact.fitted == (2, 6, 10) and exact.held_out == (4, 8) and exact.held_out_max_error == pytest.approx(0)
    off = fit_cost(n, d, [0.3 + 0.05 * x if k != 8 else 1.1 * (0.3 + 0.05 * x) for k, x in zip(n, d, strict=True)])
    assert off.held_out_max_error == pytest.approx(1 - 1 / 1.1)
    assert exact.predict(20) == pytest.approx(1.3)
    with pytest.raises(ValueError):
        fit_cost([2], [2], [0.4])


def test_real_time_held_up_to_the_first_n_that_did_not():
    """The largest N under 0.1 % late with every smaller one holding too; None when the smallest did not."""
    points = [{"joints": n, "late_share": s} for n, s in ((2, 0.0), (4, 0.0004), (6, 0.02), (8, 0.0))]
    assert held_real_time(points) == 4
    assert held_real_time([{"joints": 2, "late_share": 0.5}]) is None


def test_the_table_shows_each_point_the_fits_and_the_largest_n_held():
    """One row per N with the agent-over-floor ratio, a SAFE STOP mark, and the fits' lines."""
    points = [
        {
            "joints": n,
            "deliveries_per_period": n,
            "agent_cpu_ms_per_period": 0.5 + 0.1 * n,
            "floor_cpu_ms_per_period": 0.25 + 0.05 * n,
            "late_share": 0.0 if n < 6 else 0.3,
            "lockstep_steps_per_s": 1000.0 / n,
            "lockstep_safe_stop": {"step": 5} if n == 6 else None,
        }
        for n in (2, 4, 6)
    ]
    from dicontrol.bench.cost_curve import fits

    text = table({"points": points, "fits": fits(points)})
    assert "| 2 | 2 | 0.700 | 0.350 | 2.00 | 0.000 % | 500 |" in text
    assert "(SAFE STOP)" in text and "real time held (under 0.1 % late) up to N = 4" in text
    assert "- agent: 0.500 ms + 100.0 µs per delivery, fitted on N = 2, 6; on N = 4 left out, at most 0.0 % off" in text
