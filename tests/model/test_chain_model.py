"""Synthetic chains of N joints: valid models for both engines, and an arm that holds its posture."""

import numpy as np
import pytest

from dicontrol.common.errors import ConfigError
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.chain_model import chain_mjcf, chain_model_path
from dicontrol.model.mujoco_model import model_facts
from dicontrol.model.robots import get_robot


@pytest.mark.parametrize("n", [2, 3, 5, 14, 21, 28])
def test_chain_loads_in_mujoco_and_pinocchio_alike(n):
    """A chain of N joints loads in MuJoCo and Pinocchio with N joints and actuators and the same gravity torques."""
    import mujoco

    spec = get_robot(f"chain{n}")
    assert spec.joints == n and len(spec.task) == n and len(model_facts(spec).torque_limits) == n
    m = mujoco.MjModel.from_xml_path(str(spec.model_path))
    assert m.nq == n and m.nu == n
    d = mujoco.MjData(m)
    d.qpos[:] = spec.q0
    mujoco.mj_forward(m, d)
    model = ArmModel(spec)
    # gravity torques of the two engines agree (one model file, two readers)
    assert np.allclose(model.gravity(np.array(spec.q0)), d.qfrc_bias, atol=1e-9)


def test_model_file_is_deterministic(tmp_path, monkeypatch):
    """A chain's model file is the same bytes every time it is written, and those of the generated MJCF."""
    monkeypatch.setenv("DIC_MODEL_CACHE", str(tmp_path))
    first = chain_model_path(4).read_bytes()
    assert chain_model_path(4).read_bytes() == first == chain_mjcf(4).encode()


@pytest.mark.parametrize(
    "name,reason", [("chain1", "2..28 joints"), ("chain29", "2..28 joints"), ("chainx", "unknown robot")]
)
def test_bad_chain_names_are_refused(name, reason):
    """A chain of fewer than 2 or more than 28 joints, or an unknown name, is refused with the reason."""
    with pytest.raises(ConfigError, match=reason):
        get_robot(name)


def test_chain_holds_its_posture_in_process():
    """A six-joint chain run in process holds its start posture within 0.02 rad."""
    from dicontrol.launch.in_process import InProcessSystem
    from orchestrator.resolve import resolve_config

    system = InProcessSystem(resolve_config("chain6"))
    system.run(400)
    q = system.sim.sense()[0]
    assert np.all(np.isfinite(q))
    assert np.max(np.abs(q - np.array(get_robot("chain6").q0))) < 0.02  # rad, gravity compensated at rest


@pytest.mark.parametrize("n, pd_loop", [(9, "drive"), (12, "agent"), (28, "drive")])
def test_long_chains_stay_stable_with_their_default_damping(n, pd_loop):
    """Run 2 s in process in lockstep, the chains that went unstable with critical damping (nine joints with the
    drives, twelve with the agent split, at 1.7 and 0.8 s) and the longest make no safe stop at the chains' own
    damping ratio, and hold their posture within 0.02 rad."""
    from dicontrol.launch.in_process import InProcessSystem
    from dicontrol.model.chain_model import CHAIN_DAMPING_RATIO
    from orchestrator.resolve import resolve_config

    assert get_robot(f"chain{n}").damping_ratio == CHAIN_DAMPING_RATIO < 1.0
    system = InProcessSystem(resolve_config(f"chain{n}", pd_loop=pd_loop))
    system.run(2000)
    assert system.plant.safe_stop is None, system.plant.safe_stop
    q = system.sim.sense()[0]
    assert np.max(np.abs(q - np.array(get_robot(f"chain{n}").q0))) < 0.02
