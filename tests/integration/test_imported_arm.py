"""A UR5 from example-robot-data's URDF, imported once, on the distributed system: real processes, a real
router, MuJoCo. The tip holds K_x with the decoupler as the catalogue arms do (full size: docs/results.md)."""

import numpy as np
import pytest

from dicontrol.experiments.static_stiffness import run_static_stiffness
from dicontrol.importer.import_model import ImportOptions, import_model
from orchestrator.resolve import resolve_config

pytestmark = pytest.mark.integration


def test_an_imported_ur5_holds_its_pose_stiffness(robots, tmp_path):
    """Probed along x and about z with the decoupler, the PD in the drives: K_x to 1 % on both, every part
    reading the arm from its settings file (--robot FILE.yaml)."""
    result = import_model(
        ImportOptions(
            source=robots / "ur_description/urdf/ur5_robot.urdf", ee="tool0", name="ur5", out=tmp_path / "arms"
        )
    )
    cfg = resolve_config(str(result.settings_path), pd_loop="drive")
    run = run_static_stiffness(cfg, tmp_path / "run", modes=(True,), coordinates=("x", "rz"), magnitudes=(1.0,))
    assert run["all_settled"] and all(code == 0 for code in run["exit_codes"].values())
    K = np.array(run["with_decoupler"]["K_eff"])
    np.testing.assert_allclose(np.diag(K), [800.0, 40.0], rtol=0.01)
    assert run["with_decoupler"]["error_vs_desired"] < 0.01
