"""The prediction of a study point: the point's delays read per link class, and the delay-margin model's verdict."""

import numpy as np
import pytest

from coupler.loop_stability import spectral_radius
from dicontrol.config.impairments import parse_rule
from dicontrol.experiments.delay_margin import linear_arm, loop_for
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot
from dicontrol.studies.prediction import model_delays, predicted_growth_per_s
from orchestrator.gain_schedule import Desired, joint_gains
from orchestrator.resolve import resolve_config


def _cfg(*specs: str, **kw):
    return resolve_config("planar3r", impairments=tuple(parse_rule(s).to_dict() for s in specs), **kw)


def test_the_delays_of_each_link_class_are_read_in_control_steps():
    """angle 20 ms and cmd 3 ms at 1 kHz are 20 and 3 steps; jitter or loss make the prediction not nominal."""
    d = model_delays(_cfg("angle:delay=20ms", "cmd:delay=3ms"))
    assert (d.angle_steps, d.sense_steps, d.cmd_steps, d.nominal) == (20, 0, 3, True)
    assert model_delays(_cfg("angle:delay=20ms,jitter=2ms")).nominal is False
    assert model_delays(_cfg("sense:loss=1%")).nominal is False


def test_links_of_one_class_with_different_delays_have_no_prediction():
    """One peer link delayed and the others not: the model (one delay per class) does not hold the point."""
    cfg = _cfg("angle:0->1:delay=5ms")
    assert model_delays(cfg) is None and predicted_growth_per_s(cfg) is None


@pytest.mark.parametrize("pd_loop", ["agent", "drive"])
def test_the_prediction_is_the_delay_margin_models_verdict(pd_loop):
    """For angle delays around the margin, growth > 0 exactly where delay-margin's spectral radius reaches 1."""
    base = _cfg(pd_loop=pd_loop)
    K, B = joint_gains(ArmModel(get_robot("planar3r")), Desired.from_config(base), np.array(base.q0))
    arm = linear_arm(base)
    verdicts = []
    for d in (0, 20, 30, 40, 60):
        growth = predicted_growth_per_s(_cfg(f"angle:delay={d}ms", pd_loop=pd_loop))
        assert (growth > 0) == (spectral_radius(arm, loop_for(base, K, B, "angle", d)) >= 1.0)
        verdicts.append(growth > 0)
    assert verdicts[0] is False and verdicts[-1] is True  # stable without delay, unstable at 60 ms
