"""The 3-D arms on the distributed system, at reduced size: grla (4 agents) and panda (7 agents).

Full-size numbers (every coordinate, both decoupler settings, the 3 % step
bound) are measured by `dic report` and quoted in the README; these tests
check the same quantities on fewer probes so the suite stays short.
"""

import numpy as np
import pytest

from coupler.impedance import cartesian_inertia
from coupler.step_response import model_step_response
from dicontrol.experiments.report import shaping_inertia
from dicontrol.experiments.static_stiffness import run_static_stiffness
from dicontrol.experiments.step_response import run_step_response
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot
from orchestrator.resolve import resolve_config

QUICK = (1.0, -1.0)  # probes per coordinate (the report also loads each at half the force)


@pytest.mark.integration
def test_grla_static_stiffness_with_and_without_decoupler(tmp_path):
    """x and z loaded (y, q2 free): K_x within 1 % with the decoupler; the PD-only prediction without. On the
    drives (--pd-loop drive): without the decoupler the drives' PD alone holds the arm, as the paper's
    analog loops; the agent split of the 3-D arms is the inertia-shaping test below and the report's."""
    result = run_static_stiffness(
        resolve_config("grla", pd_loop="drive"), tmp_path, coordinates=("x", "z"), magnitudes=QUICK, in_process=True
    )  # the same numbers as over processes
    assert result["task"] == ["x", "z"] and result["all_settled"]
    assert result["with_decoupler"]["error_vs_desired"] < 0.01
    assert result["without_decoupler"]["compliance_error_vs_pd_only_prediction"] < 0.02
    assert result["without_decoupler"]["error_vs_desired"] > 0.5


@pytest.mark.integration
def test_panda_pose_stiffness_holds_a_force_and_a_torque(tmp_path):
    """6-D pose impedance, decoupler on, probed along x and about z: K_x to 1 % on those two. With the PD in
    the drives (--pd-loop drive: 7 agents at 100 Hz, the drives in the plant), in process (seven agents over Zenoh:
    the imported UR5's and the real-time tests); the agent split of the 3-D arms is the inertia-shaping test."""
    result = run_static_stiffness(
        resolve_config("panda", pd_loop="drive"),
        tmp_path,
        modes=(True,),
        coordinates=("x", "rz"),
        magnitudes=QUICK,
        in_process=True,
    )
    assert result["task"] == ["x", "rz"] and result["all_settled"]
    K = np.array(result["with_decoupler"]["K_eff"])
    np.testing.assert_allclose(np.diag(K), [800.0, 40.0], rtol=0.01)
    assert result["with_decoupler"]["error_vs_desired"] < 0.01
    # The probes along x moved the unloaded coordinates by little: the pose is held in all 6 D.
    moved = np.array([s["displacement_all"] for s in result["samples"]])
    assert np.abs(moved[:, 1:3]).max() < 1e-4 and np.abs(moved[:, 3:5]).max() < 1e-3


@pytest.mark.integration
def test_grla_nullspace_hold_gives_the_same_tip_stiffness(tmp_path):
    """--redundancy nullspace (and the PD in the drives): the self-motion held by N^T k N, the tip still sees
    K_x (1 %)."""
    cfg = resolve_config("grla", redundancy="nullspace", pd_loop="drive")
    result = run_static_stiffness(cfg, tmp_path, modes=(True,), coordinates=("x",), magnitudes=QUICK, in_process=True)
    assert result["redundancy"] == "nullspace"
    assert result["with_decoupler"]["error_vs_desired"] < 0.01


@pytest.mark.integration
def test_inertia_shaping_step_follows_the_shaped_model(tmp_path):
    """grla with M_x = its own task inertia added: the step tracks ((D + M_x) s^2 + B s + K)^-1 F within 3 %."""
    cfg = resolve_config("grla", inertia=shaping_inertia("grla", get_robot("grla").q0))
    result = run_step_response(cfg, tmp_path, displacement=0.005, window_s=2.0, in_process=True)
    assert np.allclose(np.diag(result["added_inertia"]), cfg.inertia)
    assert result["rms_error_relative"]["x"] < 0.03
    # The shaped arm is slower than the unshaped model would be: the inertia was really added.
    model = ArmModel(get_robot("grla"))
    rows = np.loadtxt(tmp_path / "response.csv", delimiter=",", skiprows=1)
    t, x = rows[:, 0], rows[:, 1]
    t_half = t[np.argmax(x > 0.5 * result["steady_state_theory"][0])]
    q0 = np.array(cfg.q0)
    D_x = cartesian_inertia(model.task_jacobian(q0), model.mass_matrix(q0))
    force = np.array(result["force"])
    x_fast = model_step_response(D_x, np.diag(cfg.damping), np.diag(cfg.stiffness), force, t)[:, 0]
    assert t_half > 1.2 * t[np.argmax(x_fast > 0.5 * result["steady_state_theory"][0])]
