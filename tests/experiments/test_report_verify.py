"""`dic report --verify-distributed`: which fields are compared, the draw, and the report's section."""

from dicontrol.experiments.report import render_report
from dicontrol.experiments.report_verify import ReportVerification, StepCheck, differing, draw_steps
from tests.experiments.test_report import _results


def test_every_measured_field_is_compared_and_the_clocks_and_processes_are_not():
    """Every measured field is compared, to the last bit, while wall clocks, exit codes and command periods are not."""
    a = {
        "rms_error": {"x": 0.01},
        "fits": [{"K": [1.0, 2.0]}],
        "wall_s": 3.0,
        "exit_codes": {"plant": 0},
        "command_periods": [10, 10],
    }
    same = {**a, "wall_s": 9.0, "exit_codes": {"plant": -15}, "command_periods": [12, 12]}
    assert differing(a, same) == ()
    assert differing(a, {**a, "fits": [{"K": [1.0, 2.0000000000000004]}]}) == ("/fits[0]/K[1]",)
    assert differing(a, {**a, "extra": None}) == ("/extra",)  # a field only one has differs
    assert differing({"k": 1}, {"k": 1.0}) == ()  # equal numbers: JSON does not keep 1 and 1.0 apart either


def test_the_draw_is_random_but_the_same_for_the_same_experiments():
    """The draw is random yet the same for the same experiments in any order; other experiments give another seed."""
    candidates = [(arm, key) for arm in ("planar3r", "panda") for key in ("static", "step", "contact", "large")]
    first, seed = draw_steps(candidates, 3)
    assert len(set(first)) == 3 and set(first) <= set(candidates)
    assert draw_steps(list(reversed(candidates)), 3) == (first, seed)
    assert draw_steps(candidates[:5], 3)[1] != seed
    assert len(draw_steps(candidates[:2], 3)[0]) == 2  # fewer candidates than asked: all of them


def test_the_report_says_what_was_verified_and_what_differed():
    """The report's section says what was verified, over which seed, and names every field that differed."""
    v = ReportVerification(
        2,
        77,
        (
            StepCheck("planar2r", "step", "step-response", (), None),
            StepCheck("planar2r", "static", "static-stiffness", ("/fits/K[0]",), None),
        ),
    )
    md = render_report(_results(), v)
    assert "## Verified over real processes" in md and "seed 77" in md and "1 gave every result the same" in md
    assert "| planar2r | step-response | yes |" in md and "| planar2r | static-stiffness | NO: `/fits/K[0]` |" in md
    assert not v.passed and "DIFFERS planar2r static-stiffness: /fits/K[0]" in v.summary()
