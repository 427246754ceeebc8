"""Section 4: the stiffness error of large loads, and eq. 41's fix (in process: the same numbers as over processes,
which `dic report --verify-distributed` checks)."""

import pytest

from dicontrol.experiments.harness import in_process_runs
from dicontrol.experiments.large_displacement import run_large_displacement
from orchestrator.resolve import resolve_config


@pytest.mark.integration
def test_eq41_correction_removes_the_large_displacement_stiffness_error(tmp_path):
    """planar2r at 3 cm: uncorrected K_eff is off by > 2 % as eq. 39 predicts (1 %); corrected within 0.5 %."""
    with in_process_runs():
        result = run_large_displacement(
            resolve_config("planar2r", pd_loop="drive"),
            tmp_path,  # the faster split
            displacements=(0.003, 0.03),
        )
    rows = {(r["correction"], r["displacement_target"]): r for r in result["rows"]}
    assert all(r["settled"] for r in rows.values())
    uncorrected, corrected = rows[(False, 0.03)], rows[(True, 0.03)]
    assert abs(uncorrected["error"]) > 0.02
    assert uncorrected["K_eq39"] == pytest.approx(uncorrected["K_eff"], rel=0.01)
    assert abs(corrected["error"]) < 0.005
    assert abs(rows[(True, 0.003)]["error"]) < 0.005
    assert (tmp_path / "large_displacement.png").stat().st_size > 10_000
