"""`dic experiment realtime-hold` and a study of real-time points, as a user runs them: real processes in real
time, the late share of command periods and the stiffness along the pushed axis."""

import csv
import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.integration

DIC = [sys.executable, "-m", "dicontrol.cli.main"]


def test_the_hold_measures_the_late_share_and_the_stiffness_in_real_time(tmp_path):
    """planar2r with the drives, 2 s, one push of 2 mm: stiffness K_x to 2 %, the late share counted."""
    out = tmp_path / "hold"
    run = subprocess.run(
        [
            *DIC,
            "experiment",
            "realtime-hold",
            "--robot",
            "planar2r",
            "--pd-loop",
            "drive",
            "--duration",
            "4",
            "--pushes",
            "1",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    result = json.loads((out / "results.json").read_text())
    assert result["config"]["mode"] == "realtime" and result["pushes"] == 1
    assert result["stiffness_measured"] == pytest.approx(result["stiffness_desired"], rel=0.02), run.stderr[-2000:]
    assert result["late_share"] is not None and 0 <= result["late_share"] <= 1
    assert run.returncode == (0 if result["passed"] else 3)  # the late share depends on the machine's load
    assert "realtime-hold on planar2r (--pd-loop drive)" in run.stdout
    refused = subprocess.run(
        [*DIC, "experiment", "realtime-hold", "--robot", "planar2r", "--in-process"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert refused.returncode != 0 and "runs in real time" in refused.stderr


def test_a_study_runs_its_real_time_points_one_at_a_time_over_processes(tmp_path):
    """Two real-time points (both splits): a row each with the late share and the stiffness error; run.json says
    they ran one at a time, each on every core; no point is verified (they ran over processes already)."""
    study = tmp_path / "hold.yaml"
    study.write_text(
        "experiment: realtime-hold\nrobot: planar2r\noptions: {duration: 2, pushes: 1}\n"
        "axes:\n  pd-loop: [agent, drive]\n"
    )
    run = subprocess.run(
        [*DIC, "study", str(study), "--out", str(tmp_path / "out")], capture_output=True, text=True, timeout=180
    )
    assert run.returncode == 0, run.stderr[-3000:]
    with open(tmp_path / "out" / "results.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["pd-loop"] for r in rows] == ["agent", "drive"] and all(r["error"] == "" for r in rows)
    for r in rows:
        assert 0 <= float(r["late_share"]) <= 1 and float(r["stiffness_error"]) < 0.02
    ran = json.loads((tmp_path / "out" / "run.json").read_text())
    assert ran["realtime_points"]["ran"] == 2 and ran["realtime_points"]["one_at_a_time"]
    assert "its points ran over real processes already" in run.stdout
    assert "ran in real time" in (tmp_path / "out" / "study.md").read_text()
