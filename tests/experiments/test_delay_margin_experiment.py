"""The delay-margin experiment: measured onsets against the model, the linear plant against MuJoCo, the verdict."""

import numpy as np
import pytest

MASS, K, B, T = 0.05, 400.0, 4.0, 1e-3


def test_measured_onset_on_the_peer_links_is_the_predicted_one(tmp_path):
    """planar3r, angle links, short runs: the in-process runs go unstable within 10 % of the predicted delay."""
    from dicontrol.experiments.delay_margin import run_delay_margin
    from orchestrator.resolve import resolve_config

    result = run_delay_margin(
        resolve_config("planar3r"), tmp_path, "angle", max_delay_s=0.2, run_s=4.0, map_rates_hz=(50.0, 100.0)
    )
    assert result["predicted_margin_s"] is not None and result["measured_margin_s"] is not None
    assert abs(result["relative_difference"]) <= 0.10
    assert (tmp_path / "delay_margin.png").stat().st_size > 10_000
    assert (tmp_path / "stability_map.png").stat().st_size > 10_000


def test_a_margin_of_one_step_is_not_called_a_match(tmp_path):
    """The local links go unstable at the first step of delay in theory and measured alike: the sweep over
    whole steps cannot compare them, and says so instead of a 0 % difference."""
    from dicontrol.experiments.delay_margin import run_delay_margin
    from orchestrator.resolve import resolve_config

    result = run_delay_margin(
        resolve_config("planar3r"), tmp_path, "local", max_delay_s=0.004, run_s=1.0, map_rates_hz=(100.0,)
    )
    assert result["predicted_margin_s"] == result["measured_margin_s"] == pytest.approx(0.001)
    assert result["resolved"] is False and result["relative_difference"] is None


@pytest.mark.parametrize("robot", ["planar3r", "panda"])
def test_the_linear_plant_steps_as_mujoco_does(robot):
    """One control period of the linear plant (substeps of implicit-damping Euler, Euler actuator filter)
    matches MuJoCo's own step of the robot's model, friction off, for a small random state and command."""
    import mujoco

    from coupler.delay_margin import _plant_substeps
    from dicontrol.experiments.delay_margin import linear_arm
    from dicontrol.model.mujoco_model import load_mujoco_model
    from dicontrol.model.robots import get_robot
    from orchestrator.resolve import resolve_config

    cfg = resolve_config(robot)
    arm = linear_arm(cfg)
    m = load_mujoco_model(get_robot(robot))
    m.opt.timestep = 1 / cfg.physics_rate_hz
    m.dof_frictionloss[:] = 0.0
    d = mujoco.MjData(m)
    q0, n = np.array(cfg.q0), m.nv
    d.qpos[:] = q0
    mujoco.mj_forward(m, d)
    g = d.qfrc_bias.copy()

    def one_period(x, u):
        d.qpos[:], d.qvel[:], d.act[:], d.ctrl[:] = q0 + x[:n], x[n : 2 * n], g + x[2 * n :], g + u
        mujoco.mj_forward(m, d)
        for _ in range(cfg.substeps):
            mujoco.mj_step(m, d)
        return np.concatenate([d.qpos - q0, d.qvel, d.act - g])

    rng = np.random.default_rng(0)
    x = np.concatenate([rng.normal(0, 1e-4, n), rng.normal(0, 1e-3, n), rng.normal(0, 1e-2, n)])
    u = rng.normal(0, 1e-2, n)
    real = one_period(x, u) - one_period(np.zeros(3 * n), np.zeros(n))
    A, B, _ = _plant_substeps(arm, cfg.dt, cfg.substeps)
    assert np.linalg.norm(A @ x + B @ u - real) < 1e-4 * np.linalg.norm(real)


@pytest.mark.parametrize(
    "predicted, measured, code, said",
    [
        (0.050, 0.052, 0, None),
        (0.050, 0.060, 3, "+20.0 % from the prediction"),
        (0.005, 0.001, 3, "-80.0 % from the prediction"),  # one step measured against five predicted: a miss
        (0.001, 0.001, 0, "one control step in theory and measured alike"),
        (0.050, None, 3, "no onset within the sweep (measured)"),
    ],
)
def test_the_command_fails_when_the_onset_misses_the_prediction(monkeypatch, capsys, predicted, measured, code, said):
    """The command exits 1 when the onset misses the prediction or is not found, saying why; a match exits 0."""
    import dicontrol.experiments.delay_margin as dm
    from dicontrol.cli.main import main

    def fake(cfg, out_dir, link, max_delay_s=None, run_s=None):
        p, m = (None if v is None else round(v / cfg.dt) for v in (predicted, measured))
        resolved = not (p is not None and m is not None and max(p, m) <= 1)
        diff = (m - p) / p if p and m and max(p, m) > 1 else None
        return {
            "predicted_margin_s": predicted,
            "measured_margin_s": measured,
            "resolved": resolved,
            "relative_difference": diff,
        }

    monkeypatch.setattr(dm, "run_delay_margin", fake)
    assert main(["experiment", "delay-margin", "--robot", "planar3r", "--link", "angle"]) == code
    err = capsys.readouterr().err
    assert (said in err) if said else "delay-margin:" not in err


def test_with_the_pd_in_the_drives_the_measured_peer_link_onset_is_the_predicted_one(tmp_path):
    """planar3r, --pd-loop drive, angle links: the in-process runs go unstable within 10 % of the drive
    model's predicted delay."""
    from dicontrol.experiments.delay_margin import run_delay_margin
    from orchestrator.resolve import resolve_config

    result = run_delay_margin(
        resolve_config("planar3r", pd_loop="drive"),
        tmp_path,
        "angle",
        max_delay_s=0.2,
        run_s=4.0,
        map_rates_hz=(100.0,),
    )
    assert result["predicted_margin_s"] is not None and result["measured_margin_s"] is not None
    assert abs(result["relative_difference"]) <= 0.10, result["relative_difference"]
