"""Experiments on an arm that is already running (`--connect`): other hosts, containers, a long-lived arm."""

import json
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.integration


def _experiment(*args):
    return subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "experiment", *args], capture_output=True, text=True, timeout=240
    )


def test_a_step_response_on_the_running_arm_settles_at_k_inverse_f_and_leaves_it_as_it_was(
    running_system, tmp_path, capsys
):
    """Without --robot (the running arm says which); then flags that the running arm would silently ignore, or
    another robot, are refused (asked in this process: the refusals need the running arm, not a launch)."""
    from dicontrol.cli.main import main

    cfg, system, client, endpoint = running_system
    res = _experiment("step-response", "--connect", endpoint, "--out", str(tmp_path))
    assert res.returncode in (0, 3), res.stderr[-2000:]  # 3: ran, and the 3 % bound was not met
    result = json.loads((tmp_path / "results.json").read_text())
    assert result["exit_codes"] == {}  # nothing was launched, nothing stopped
    steady = result["steady_state_theory"][0]
    x = np.loadtxt(tmp_path / "response.csv", delimiter=",", skiprows=1)
    # 2 %: a 10 mm step on planar3r ends 1.5 % beyond K^-1 F on a launched arm too (the arm's nonlinearity)
    assert np.mean(x[x[:, 0] > 1.8, 1]) == pytest.approx(steady, rel=0.02)
    assert result["rms_error_relative"]["x"] < 0.10
    assert "on the arm running at" in res.stderr
    for i in range(3):
        assert client.agent_stats(i).decoupler is True  # as it was
    assert client.pairs[-1][0].wrench == (0.0,) * 6
    # the experiment's client held the running plant only while it waited: no limit of its was left to lapse
    # (its first limit can reach the plant before its state subscription does; it then asks where the plant is)
    assert client.plant_stats().step_limit_lapses == 0

    capsys.readouterr()
    refused = ["static-stiffness", "--robot", "planar3r", "--connect", endpoint, "--stiffness", "100,100,10"]
    assert main(["experiment", *refused, "--out", str(tmp_path / "refused")]) == 2
    assert "these settings would be ignored: stiffness" in capsys.readouterr().err
    other = ["step-response", "--robot", "panda", "--connect", endpoint, "--out", str(tmp_path / "panda")]
    assert main(["experiment", *other]) == 2
    err = capsys.readouterr().err
    assert "the arm running at" in err and "is a planar3r" in err


def test_an_experiment_without_robot_or_connect_says_what_it_needs(capsys):
    """An experiment given neither --robot nor --connect exits 2 saying it needs one of them."""
    from dicontrol.cli.main import main

    assert main(["experiment", "static-stiffness", "--out", "unused"]) == 2
    assert "needs --robot R (or --connect to a running arm)" in capsys.readouterr().err
