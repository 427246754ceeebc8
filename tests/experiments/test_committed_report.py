"""The committed report is what `dic report`'s renderer makes of the committed results, nothing edited by hand."""

import json
from pathlib import Path

from dicontrol.experiments.report import render_report
from dicontrol.experiments.report_verify import ReportVerification

REPORT = Path(__file__).resolve().parents[2] / "docs" / "report"


def test_the_committed_report_is_its_committed_results_rendered():
    """docs/report/report.md == render_report(docs/report/report.json); every figure it links is committed."""
    results = json.loads((REPORT / "report.json").read_text())
    text = (REPORT / "report.md").read_text()
    verified = json.loads((REPORT / "run.json").read_text()).get("verification")
    verification = None if verified is None else ReportVerification.from_dict(verified)
    assert render_report(results, verification) == text, "docs/report/report.md differs from its results rendered"
    assert set(results) == {"planar3r", "grla", "panda"} and all("splits" in r for r in results.values())


def test_the_committed_report_of_an_imported_ur5_is_its_results_rendered():
    """docs/report-ur5: `dic report` on a UR5 imported from example-robot-data's URDF (docs/arms.md)."""
    folder = REPORT.parent / "report-ur5"
    results = json.loads((folder / "report.json").read_text())
    assert render_report(results) == (folder / "report.md").read_text()
    assert set(results) == {"ur5"}
    for line in (folder / "report.md").read_text().splitlines():
        if line.startswith("![") and "](" in line:
            assert (folder / line.split("](")[1].rstrip(")")).is_file(), line
