"""The delay-margin experiment's verdict on measured against predicted onsets (pure: no arm launched)."""

from dicontrol.experiments.delay_margin import MARGIN_TOLERANCE, margin_verdict


def margin(predicted, measured, dt=1e-3):
    """A run_delay_margin result with only the fields the verdict reads, onsets in control steps."""
    resolved = not (predicted is not None and measured is not None and max(predicted, measured) <= 1)
    diff = (measured - predicted) / predicted if predicted and measured and max(predicted, measured) > 1 else None
    return {
        "predicted_margin_s": None if predicted is None else predicted * dt,
        "measured_margin_s": None if measured is None else measured * dt,
        "resolved": resolved,
        "relative_difference": diff,
    }


def test_onsets_within_the_tolerance_pass_and_outside_fail():
    """An onset within the tolerance of the prediction passes, and one outside it fails naming its links."""
    inside = round(50 * (1 + 0.9 * MARGIN_TOLERANCE))
    outside = round(50 * (1 + 1.5 * MARGIN_TOLERANCE))
    assert margin_verdict({"angle": margin(50, inside)}) == ([], [])
    failures, notes = margin_verdict({"angle": margin(50, 50), "local": margin(50, outside)})
    assert notes == [] and len(failures) == 1 and "local links' measured onset is +" in failures[0]


def test_an_onset_found_on_one_side_only_fails_and_one_step_on_both_is_a_note():
    """An onset found on one side only fails naming the side that lacks it; one step on both sides is only a note."""
    failures, _ = margin_verdict({"angle": margin(None, 40)})
    assert len(failures) == 1 and "no onset within the sweep (predicted)" in failures[0]
    failures, _ = margin_verdict({"local": margin(3, None)})
    assert "(measured)" in failures[0]
    failures, notes = margin_verdict({"local": margin(1, 1)})
    assert failures == [] and len(notes) == 1 and "one control step" in notes[0]
