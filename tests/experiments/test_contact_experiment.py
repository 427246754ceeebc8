"""The contact experiment's checks before it launches anything, its theory, and its summary."""

from pathlib import Path

import numpy as np
import pytest

from dicontrol.common.errors import ConfigError
from dicontrol.experiments.contact import approach_metrics, predictions, run_contact, summary
from dicontrol.model.surfaces import facing, parse_surface
from orchestrator.resolve import resolve_config


@pytest.mark.parametrize(
    "environment, reason",
    [
        ("wall:normal=-x,offset=0.96", "is rigid: the contact delay margin needs a soft surface"),
        ("wall:normal=-x,offset=0.90,stiffness=5000", "starts 48.7 mm inside"),
    ],
)
def test_refused_before_anything_runs(tmp_path: Path, environment, reason):
    """A rigid surface, or one the tip starts inside, is refused before anything is launched."""
    with pytest.raises(ConfigError, match=reason):
        run_contact(resolve_config("planar3r", environment=(environment,)), tmp_path)


def test_a_box_is_pressed_on_the_face_the_tip_looks_at():
    """A box is pressed on the face the tip looks at: that face's normal and offset."""
    box = parse_surface("box:x=1.0,y=0,z=1.04,sx=0.1,sy=0.2,sz=0.2")
    face = facing(box, (0.94, 0.0, 1.04))
    assert face.normal == "-x" and face.offset == pytest.approx(0.95)


def test_theory_without_the_decoupler_is_stiffer_and_friction_holds_it():
    """planar3r: the PD loops alone are stiffer along x than K_x; frictionless and stuck tips differ, and the
    stuck one names the tangential force friction must carry."""
    cfg = resolve_config("planar3r")
    q = np.array(cfg.q0)
    free = predictions(cfg, parse_surface("wall:normal=-x,offset=1,stiffness=5000,friction=0"), 0.005, q)
    stuck = predictions(cfg, parse_surface("wall:normal=-x,offset=1,stiffness=5000,friction=0.3"), 0.005, q)
    assert free["decoupler"]["force_n"] == pytest.approx(400 * 5000 / 5400 * 0.005)
    assert stuck["decoupler"]["force_n"] == pytest.approx(free["decoupler"]["force_n"])
    assert free["pd_only"]["arm_stiffness_n_per_m"] > 400 and free["pd_only"]["tangential_force_n"] == 0
    assert stuck["pd_only"]["arm_stiffness_n_per_m"] != pytest.approx(free["pd_only"]["arm_stiffness_n_per_m"])
    assert stuck["pd_only"]["tangential_force_n"] > 0


def test_approach_metrics_count_bounces_and_settling():
    """The approach metrics give the first touch, the bounces, the peak over the steady force and the settling time."""
    t = np.arange(10) * 0.1
    force = np.array([0, 0, 2, 0, 3, 2.2, 2.0, 2.0, 2.0, 2.0])
    m = approach_metrics(t, force, 2.0)
    assert (m["touch_s"], m["bounces"], m["peak_over_steady"]) == (pytest.approx(0.2), 1, 1.5)
    assert m["settle_s"] == pytest.approx(0.6)


def test_summary_says_when_the_tip_would_slide():
    """The summary says when the tip would slide (the force along the surface) and how the approach went."""
    phase = {
        "force_measured_n": 2.0,
        "force_predicted_n": 2.0,
        "relative_error": 0.0,
        "force_estimated_n": None,
        "settle_s": 1.0,
    }
    th = {"within_friction_cone": True, "tangential_force_n": 0.0}
    result = {
        "robot": "planar3r",
        "pd_loop": "drive",
        "surface": "wall",
        "depth_m": 0.005,
        "margins": [],
        "passed": True,
        "decoupler": {**phase, "bounces": 0, "touch_s": 0.5, "peak_over_steady": 1.1},
        "pd_only": phase,
        "theory": {"decoupler": th, "pd_only": {**th, "within_friction_cone": False, "tangential_force_n": 1.5}},
    }
    lines = summary(result)
    assert any("1.500 N along the surface" in line and "the tip slides" in line for line in lines)
    assert any("approach: touched after 0.50 s, peak/steady 1.10, 0 bounces" in line for line in lines)
