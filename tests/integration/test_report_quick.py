"""`dic report` as a user runs it, at the reduced size (`--quick`): every experiment of the report on its default
path, the lockstep ones in process on a local Dask cluster, the real-time ones and one experiment's verification over
real processes; a page whose every figure is there."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from dicontrol.experiments.harness import in_process_runs
from dicontrol.experiments.report import QUICK, report_steps
from dicontrol.experiments.splits import split_lockstep
from orchestrator.resolve import resolve_config

pytestmark = pytest.mark.integration


def test_a_quick_report_runs_every_experiment_verifies_and_links_every_figure(tmp_path):
    """Exit 0; each of the arm's experiments filed; one verified equal over real processes (the default is three); the
    page says it is a quick run and each figure it links exists."""
    out = tmp_path / "report"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "report",
            "--robots",
            "planar2r",
            "--quick",
            "--out",
            str(out),
            "--verify-distributed",
            "1",
        ],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-4000:]
    results = json.loads((out / "report.json").read_text())["planar2r"]
    keys = {s.key for s in report_steps("planar2r", "planar2r", None, QUICK)}
    filed = set(results) | {f"splits_{split}" for split in ("agent", "drive")}
    filed |= {f"splits_{split}_realtime" for split in ("agent", "drive")}
    assert keys <= filed, keys - filed
    # the paper's static experiment (figs. 4-5), planar2r on its agents: with the decoupler K_eff within 1 % of
    # K_x; without, within 2 % of J^-T diag(Z) J^-1, and far from K_x; its files written
    static = results["static"]
    assert static["all_settled"] and static["passed"]
    assert static["with_decoupler"]["error_vs_desired"] < 0.01
    assert static["without_decoupler"]["error_vs_pd_only_prediction"] < 0.02
    assert static["without_decoupler"]["error_vs_desired"] > 0.2
    folder = out / "planar2r" / "static-stiffness"
    assert (folder / "samples.csv").read_text().count("\n") == len(static["samples"]) + 1
    assert (folder / "force_displacement.png").stat().st_size > 10_000
    # the paper's dynamic experiment (figs. 6-7), planar2r: recorded from its exact onset, ends at K^-1 F (2 %: a
    # 1 cm step ends beyond it by the arm's nonlinearity), tracks eq. 24 loosely
    step = out / "planar2r" / "step-response"
    rows = np.loadtxt(step / "response.csv", delimiter=",", skiprows=1)
    t, x_meas = rows[:, 0], rows[:, 1]
    assert t[0] == pytest.approx(0.0, abs=1e-9) and x_meas[0] == pytest.approx(0.0, abs=1e-5)
    steady = results["step"]["steady_state_theory"][0]
    assert np.mean(x_meas[t > t[-1] - 0.3]) == pytest.approx(steady, rel=0.02)
    assert results["step"]["rms_error_relative"]["x"] < 0.10 and results["step"]["samples"] == len(t)
    assert (step / "step_response.png").stat().st_size > 10_000
    assert set(results["splits"]["splits"]) == {"agent", "drive"}
    # each split's real time, over real processes: simulated time keeps wall time, every part's CPU per
    # simulated second is read from /proc, and the drive split's agents use less of it than the agent split's
    # (they compute once a period instead of every step)
    realtime = {split: r["realtime"] for split, r in results["splits"]["splits"].items()}
    for rt in realtime.values():
        assert rt["sim_over_wall"] == pytest.approx(1.0, abs=0.05)
        assert set(rt["cpu_ms_per_sim_s"]) == {"router", "orchestrator", "plant", "agent0", "agent1"}
        assert all(v is not None and v > 0 for v in rt["cpu_ms_per_sim_s"].values())
        assert rt["late_share"] is not None and sum(rt["command_periods"]) > 0
    assert realtime["drive"]["cpu_ms_per_sim_s_agent_mean"] < realtime["agent"]["cpu_ms_per_sim_s_agent_mean"]
    # the default split's row comes from the report's own experiments: split_lockstep run on it here, at the same
    # sizes, measures the same numbers, bit for bit
    with in_process_runs():
        again = split_lockstep(
            resolve_config("planar2r"),
            tmp_path / "splits-again",
            "agent",
            magnitudes=QUICK.probe_magnitudes,
            window_s=QUICK.step_window_s,
            run_s=QUICK.margin_run_s,
        )
    row = {k: v for k, v in results["splits"]["splits"]["agent"].items() if k != "realtime"}
    assert json.loads(json.dumps(again, default=lambda v: v.item())) == row
    meta = json.loads((out / "run.json").read_text())
    assert meta["size"] == "quick"
    assert {(s["arm"], s["key"]) for s in meta["steps"]} == {("planar2r", k) for k in keys}
    assert all(s["wall_s"] > 0 for s in meta["steps"]) and set(meta["phases"]) == {
        "lockstep_s",
        "verification_s",
        "realtime_s",
    }
    assert meta["verification"]["asked"] == 1 and meta["verification"]["passed"], meta["verification"]
    page = (out / "report.md").read_text()
    assert "This is a quick run" in page
    figures = re.findall(r"\]\(([^)]+\.png)\)", page)
    assert len(figures) >= 8, figures
    missing = [f for f in figures if not (out / f).is_file()]
    assert not missing, missing
