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


@pytest.mark.integration
def test_on_grla_the_torque_rate_limit_makes_the_largest_load_run_away_into_a_safe_stop(tmp_path):
    """grla, 200 N (10 cm at 2,000 N/m) as a step, the PD in the agents: the default torque-rate limit (1 N m per
    1 ms step) clips the impedance law's torque for so long that the loop runs away, a joint passes its velocity
    limit and the plant makes its safe stop (recorded in the row, not called a stiffness); without the limit the
    same load settles, at the uncorrected error eq. 39 predicts."""
    rows = {}
    with in_process_runs():
        for limit in ("default", None):
            overrides = {} if limit == "default" else {"torque_rate_limit_nm_per_s": None}
            result = run_large_displacement(
                resolve_config("grla", **overrides), tmp_path / str(limit), displacements=(0.1,), corrections=(False,)
            )
            rows[limit] = result["rows"][0]
    limited, free = rows["default"], rows[None]
    assert limited["safe_stop"] is not None and not limited["settled"], limited
    assert abs(limited["safe_stop"]["velocity_rad_s"]) > limited["safe_stop"]["limit_rad_s"]
    assert free["safe_stop"] is None and free["settled"], free
    assert free["K_eq39"] == pytest.approx(free["K_eff"], rel=0.01)
    assert -0.15 < free["error"] < -0.02  # the large displacement's own error, which eq. 41 corrects
