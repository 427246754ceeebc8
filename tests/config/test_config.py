"""Configuration values are checked, and errors name what would have been valid."""

import pytest

from dicontrol.common.errors import ConfigError
from dicontrol.config.system_config import SystemConfig
from orchestrator.resolve import resolve_config


def test_defaults_resolve_with_positive_damping():
    """Robot defaults plus near-critical damping give a valid configuration that survives a round trip."""
    cfg = resolve_config("planar3r")
    assert len(cfg.damping) == 3 and all(b > 0 for b in cfg.damping)
    assert SystemConfig.from_dict(cfg.to_dict()) == cfg


@pytest.mark.parametrize(
    "kwargs, reason",
    [
        ({"stiffness": (400.0, 250.0)}, r"stiffness needs 3 values \(x, z, phi\), got 2"),
        ({"stiffness": (400.0, -1.0, 15.0)}, "stiffness for z must be > 0"),
        ({"q0": (0.1, 0.2)}, "q0 needs 3 values"),
        ({"rate_hz": 1000.0, "decoupler_rate_hz": 300.0}, "integer multiple of decoupler_rate_hz"),
        ({"peer_latency_steps": 0}, "peer_latency_steps"),
        ({"mode": "warp"}, "valid modes: lockstep, realtime"),
        ({"seed": -1}, "seed must be an integer >= 0"),
        (
            {
                "impairments": (
                    {"link": "sense", "src": None, "dst": None, "values": {"loss": 0.9}},
                    {"link": "sense", "src": None, "dst": None, "values": {"burst": 5.0}},
                )
            },
            "cannot be reached",
        ),
        ({"impairments": ({"link": "cmd", "src": 5, "dst": None, "values": {"delay_s": 0.001}},)}, "names joint 5"),
        ({"stiffness": (1e8, 250.0, 15.0)}, "stiffness for x must be at most 100000"),
    ],
)
def test_bad_values_are_refused_with_the_valid_choices(kwargs, reason):
    """Each bad configuration value is refused with a message naming the valid choices or the limit."""
    with pytest.raises(ConfigError, match=reason):
        resolve_config("planar3r", **kwargs)


def test_singular_start_posture_is_refused():
    """A stretched-out planar arm has a singular Jacobian: refused before anything starts."""
    with pytest.raises(ConfigError, match="singular"):
        resolve_config("planar2r", q0=(0.3, 0.0))


def test_unknown_fields_are_refused():
    """A configuration with a field it does not know is refused."""
    with pytest.raises(ConfigError, match="unknown configuration fields"):
        SystemConfig.from_dict({**resolve_config("planar2r").to_dict(), "bogus": 1})


def test_a_path_out_of_reach_is_refused_before_anything_starts():
    """A 5 m circle cannot be followed by a 1.1 m arm: refused with the time it leaves the workspace."""
    with pytest.raises(ConfigError, match="leaves the workspace|singular"):
        resolve_config("planar3r", path="circle", path_amplitude_m=5.0)
    spec = resolve_config("planar3r", path="line", path_amplitude_m=0.05).path_spec  # within reach: accepted
    assert spec is not None and spec.shape == "line" and spec.amplitude_m == 0.05


@pytest.mark.parametrize(
    ("decoupler_hz", "asked_hz", "fitted_hz"),
    [
        (100.0, 10.0, 10.0),  # divides: kept
        (25.0, 10.0, 25.0 / 3),  # 12.5 or 8.33: 8.33 is nearer 10
        (100.0, 30.0, 100.0 / 3),  # 33.3 or 25: 33.3 is nearer
        (100.0, 40.0, 100.0 / 3),  # 50 or 33.3: a tie goes to the lower rate
        (50.0, 200.0, 50.0),  # faster than the decoupler: the decoupler's rate
    ],
)
def test_the_estimate_takes_the_nearest_rate_that_divides_the_decoupler(decoupler_hz, asked_hz, fitted_hz):
    """fitted_estimate_rate_hz picks decoupler/m nearest the asked rate, ties to the lower one."""
    from dicontrol.config.system_config import fitted_estimate_rate_hz

    assert fitted_estimate_rate_hz(decoupler_hz, asked_hz) == pytest.approx(fitted_hz, rel=1e-12)


def test_a_decoupler_rate_the_estimate_cannot_divide_is_accepted_and_the_change_is_said(caplog):
    """A 25 Hz decoupler with the 10 Hz estimate resolves: the estimate every 3 decoupler periods, and a warning."""
    cfg = resolve_config("planar3r", decoupler_rate_hz=25.0, schedule_rate_hz=25.0)
    assert cfg.estimate_rate_hz == 10.0 and cfg.estimate_period_steps == 3 * cfg.decoupler_period_steps == 120
    assert cfg.estimate_rate_note is not None and "8.333 Hz" in cfg.estimate_rate_note
    assert any("8.333 Hz" in r.getMessage() for r in caplog.records)
    assert resolve_config("planar3r").estimate_rate_note is None  # the default divides: nothing to say
