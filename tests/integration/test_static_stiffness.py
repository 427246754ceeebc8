"""The paper's static experiment (figs. 4-5) on the distributed system, with the issue's bounds."""

import contextlib
import json

import pytest

from dicontrol.experiments.harness import in_process_runs
from dicontrol.experiments.static_stiffness import run_static_stiffness
from orchestrator.resolve import resolve_config


@pytest.mark.integration
@pytest.mark.parametrize(
    "robot, coordinates, pd_loop", [("planar3r", ("x", "phi"), "drive")]
)  # planar2r with its agents: the quick report's run of it (tests/integration/test_report_quick.py)
def test_static_stiffness_with_and_without_decoupler(robot, coordinates, pd_loop, tmp_path):
    """With the decoupler K_eff is within 1 % of K_x; without, within 2 % of J^-T diag(Z) J^-1.

    planar3r is probed along x and phi only (a force and a torque) to keep the suite short; the
    full 3x3 is measured by `dic experiment static-stiffness` and the report. planar2r runs on its
    agents, planar3r on its drives (--pd-loop drive, about three times faster in lockstep).
    """
    # planar2r in process (the experiment's logic), planar3r over real processes (the distributed path)
    with in_process_runs() if robot == "planar2r" else contextlib.nullcontext():
        result = run_static_stiffness(
            resolve_config(robot, pd_loop=pd_loop), tmp_path, coordinates=coordinates, magnitudes=(1.0, -1.0)
        )  # the report also loads each at half the force
    assert result["all_settled"]
    assert result["with_decoupler"]["error_vs_desired"] < 0.01
    assert result["without_decoupler"]["error_vs_pd_only_prediction"] < 0.02
    # The decoupler matters: without it the stiffness is far from the programmed one.
    assert result["without_decoupler"]["error_vs_desired"] > 0.2
    assert all(code == 0 for code in result["exit_codes"].values())
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["passed"] and len(saved["samples"]) == len(result["samples"])
    assert (tmp_path / "samples.csv").read_text().count("\n") == len(result["samples"]) + 1
    assert (tmp_path / "force_displacement.png").stat().st_size > 10_000
