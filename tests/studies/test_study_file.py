"""A study file: the product of its axes and seeds, every point checked before anything runs, keys by content."""

from pathlib import Path

import pytest

from dicontrol.studies.study_file import StudyError, load_study

GRID = """
experiment: step-response
robot: planar2r
options: {pd-loop: drive}
axes:
  impair: ["angle:delay=0ms", ["angle:delay=10ms", "cmd:loss=1%"]]
  pd-loop: [agent, drive]
seeds: [1, 2]
"""


def _study(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "study.yaml"
    path.write_text(text)
    return path


def test_the_points_are_the_product_of_the_axes_with_the_seeds_innermost(tmp_path):
    """2 impairments × 2 splits × 2 seeds = 8 points in the file's order; each point's options are the study's
    with its axis values over them, as `dic experiment` flags."""
    study = load_study(_study(tmp_path, GRID))
    assert len(study.points) == 8 and study.axis_names == ("impair", "pd-loop")
    first, second, last = study.points[0], study.points[1], study.points[-1]
    assert first.axes == (("impair", "angle:delay=0ms"), ("pd-loop", "agent")) and first.seed == 1
    assert second.axes == first.axes and second.seed == 2
    assert last.axes == (("impair", ["angle:delay=10ms", "cmd:loss=1%"]), ("pd-loop", "drive"))
    assert "--impair=angle:delay=10ms" in last.argv and "--impair=cmd:loss=1%" in last.argv
    assert "--pd-loop=drive" in last.argv and "--seed=2" in last.argv
    assert last.label() == "impair=angle:delay=10ms+cmd:loss=1% pd-loop=drive seed=2"


def test_a_point_is_keyed_by_what_decides_its_result(tmp_path):
    """The same file gives the same keys; a point differing only in its seed or delay has another key."""
    a, b = load_study(_study(tmp_path, GRID)), load_study(_study(tmp_path, GRID))
    assert [p.key for p in a.points] == [p.key for p in b.points]
    assert len({p.key for p in a.points}) == 8


@pytest.mark.parametrize(
    ("change", "reason"),
    [
        ("experiment: step-response", "unknown key 'colour'"),
        ("axes:\n  pd-loop: [agent, sideways]", "point 1 (pd-loop=sideways seed=0): pd-loop must be one of"),
        ("axes:\n  stifness: [1]", "unknown option 'stifness'"),
        ("axes:\n  drive-lead: [5]\n  pd-loop: [drive, agent]", "point 1 (drive-lead=5 pd-loop=agent seed=0)"),
        ("axes:\n  impair: ['angle:delay=-3ms']", "point 0"),
        ("options: {robot: panda}", "robot cannot be set in a study's options"),
        ("seeds: [1, 1]", "seeds repeat"),
        ("axes:\n  axis: [x, q9]", "point 1 (axis=q9 seed=0): axis 'q9' is not a task coordinate"),
    ],
)
def test_a_bad_point_is_refused_before_anything_runs_naming_it_and_the_reason(tmp_path, change, reason):
    """An unknown option, a bad value or an impossible combination: StudyError with the point and the reason."""
    text = "experiment: step-response\nrobot: planar2r\n" + change + ("\ncolour: red" if "colour" in reason else "")
    with pytest.raises(StudyError, match=None) as caught:
        load_study(_study(tmp_path, text))
    assert reason in str(caught.value), str(caught.value)


def test_an_experiment_a_study_cannot_run_is_refused_with_the_valid_ones(tmp_path):
    """`experiment: path` names the experiments a study can run."""
    with pytest.raises(StudyError, match="valid: step-response, static-stiffness, delay-margin"):
        load_study(_study(tmp_path, "experiment: path\nrobot: planar2r\n"))


def test_an_impairment_field_axis_adds_its_rule_after_the_points_impair_rules(tmp_path):
    """`angle:jitter: [0ms, 5ms]` with `impair: angle:delay=20ms`: the point's rules are the delay, then the jitter
    (rules apply in order); a field that does not exist is refused as an unknown option."""
    study = load_study(
        _study(
            tmp_path,
            "experiment: step-response\nrobot: planar2r\noptions: {impair: "
            "'angle:delay=20ms'}\naxes:\n  angle:jitter: [0ms, 5ms]\n",
        )
    )
    assert [a for a in study.points[1].argv if a.startswith("--impair")] == [
        "--impair=angle:delay=20ms",
        "--impair=angle:jitter=5ms",
    ]
    with pytest.raises(StudyError, match="unknown option 'angle:wobble'"):
        load_study(_study(tmp_path, "experiment: step-response\nrobot: planar2r\naxes:\n  angle:wobble: [1]\n"))


def test_a_step_along_a_joint_angle_is_refused_before_anything_runs(tmp_path):
    """panda's q2 is a task coordinate no end-effector wrench loads: the study names the point, as the
    experiment itself would refuse it."""
    with pytest.raises(StudyError, match="point 0 .*axis 'q2' is a joint angle of panda"):
        load_study(_study(tmp_path, "experiment: step-response\nrobot: panda\naxes:\n  axis: [q2]\n"))


def test_contact_and_real_time_points_are_studies_too_and_a_real_time_point_says_so(tmp_path):
    """contact points run in lockstep; realtime-hold points, and any point of `mode: realtime`, run in real time."""
    contact = load_study(
        _study(
            tmp_path,
            "experiment: contact\nrobot: planar3r\noptions: {no-margin: true}\naxes:\n  depth: [0.002, 0.005]\n",
        )
    )
    assert [p.realtime for p in contact.points] == [False, False]
    assert contact.points[0].key != contact.points[1].key  # the depth is the experiment's own parameter
    hold = load_study(
        _study(tmp_path, "experiment: realtime-hold\nrobot: planar3r\naxes:\n  pd-loop: [agent, drive]\n")
    )
    assert [p.realtime for p in hold.points] == [True, True]
    step = load_study(
        _study(tmp_path, "experiment: step-response\nrobot: planar2r\naxes:\n  mode: [lockstep, realtime]\n")
    )
    assert [p.realtime for p in step.points] == [False, True]
    with pytest.raises(StudyError, match="too short for 3 pushes"):
        load_study(_study(tmp_path, "experiment: realtime-hold\nrobot: planar3r\noptions: {duration: 4, pushes: 3}\n"))
    with pytest.raises(StudyError, match="delay-margin point sweeps lockstep runs"):
        load_study(
            _study(tmp_path, "experiment: delay-margin\nrobot: planar3r\noptions: {link: angle, mode: realtime}\n")
        )
    with pytest.raises(StudyError, match="in-process cannot be set"):
        load_study(_study(tmp_path, "experiment: step-response\nrobot: planar2r\noptions: {in-process: true}\n"))
