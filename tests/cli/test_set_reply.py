"""`dic set` answers people with a sentence and scripts with JSON (--json)."""

from dicontrol.cli.part_commands import set_reply_text


def test_the_reply_says_when_the_change_takes_effect_and_the_posture_solved():
    """The step it takes effect at, the filter's time constant in ms, the solved posture for a pose."""
    text = set_reply_text(
        {"ok": True, "effective_k": 1200, "filter_per_step": 0.005, "time_constant_s": 0.2, "q0": [0.1, -0.25, 0.3]},
        pose=[0.45, 0.19, 0.4],
    )
    assert text.splitlines() == [
        "pose 0.45, 0.19, 0.4: accepted, in effect from step 1200",
        "  reached through the agents' filter: 63 % after 200 ms",
        "  equilibrium posture solved: 0.1000, -0.2500, 0.3000 rad",
    ]
    assert set_reply_text({"ok": True, "effective_k": 7, "time_constant_s": 0.0}) == "accepted, in effect from step 7"
