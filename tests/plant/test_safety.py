"""The safety layer: the agents' torque-rate limit and the plant's velocity-limit safe stop, each seen acting."""

import numpy as np
import pytest

from dicontrol.common.errors import ConfigError
from dicontrol.launch.in_process import InProcessSystem
from joint_agent.control_law import rate_limited
from orchestrator.resolve import resolve_config
from plant.safe_stop import velocity_violation


def test_rate_limited_moves_at_most_one_step():
    """A command moves at most one step's limit from the last, either way; with no last one or no limit it passes."""
    assert rate_limited(10.0, 2.0, 1.0) == 3.0
    assert rate_limited(-10.0, 2.0, 1.0) == 1.0
    assert rate_limited(2.4, 2.0, 1.0) == 2.4
    assert rate_limited(10.0, None, 1.0) == 10.0 and rate_limited(10.0, 2.0, None) == 10.0


def _largest_command_step(cfg, steps=300):
    """The largest change of any agent's desired torque from one step to the next [N m]."""
    system = InProcessSystem(cfg)
    previous = None
    largest = 0.0
    for _ in range(steps):
        system.step()
        u = np.array([a.core.last_tau_cmd for a in system.agents])
        if previous is not None:
            largest = max(largest, float(np.max(np.abs(u - previous))))
        previous = u
    return largest


def test_rate_limit_bounds_every_command_step():
    """A 0.3 rad step away from the equilibrium asks for a jump in torque: limited to 1 N m per 1 ms step."""
    q0 = (0.5, -1.2, 0.6)
    start = (0.8, -1.2, 0.6)
    # without the velocity limit: its brakes would stop the motion that asks for the torque
    unlimited = _largest_command_step(
        resolve_config("planar3r", q0=q0, q_start=start, velocity_limit_scale=None, torque_rate_limit_nm_per_s=None)
    )
    limited = _largest_command_step(resolve_config("planar3r", q0=q0, q_start=start, velocity_limit_scale=None))
    assert unlimited > 5.0  # without the limit the first steps jump by several N m
    assert limited <= 1.0 + 1e-9


def test_velocity_beyond_the_limit_stops_the_arm_and_keeps_it_stopped():
    """A joint beyond its velocity limit stops the arm, and the brakes hold it where it stopped, not at equilibrium."""
    # The arm starts 0.3 rad from its equilibrium and is pulled back; a limit of 0.15 rad/s trips on the way.
    cfg = resolve_config("planar3r", q_start=(0.8, -1.2, 0.6), velocity_limit_scale=0.05)
    system = InProcessSystem(cfg)
    system.run(400)
    stop = system.plant.snapshot()["safe_stop"]
    assert stop is not None and abs(stop["velocity_rad_s"]) > stop["limit_rad_s"] == pytest.approx(0.15)
    q_held = system.sim.sense()[0]
    system.run(1000)  # one more second: the agents still command the equilibrium, the brakes hold
    q, dq, _ = system.sim.sense()
    assert np.all(np.isfinite(q))
    assert np.max(np.abs(dq)) < 0.01
    assert np.max(np.abs(q - q_held)) < 0.005  # rad: held where it stopped, not pulled to the equilibrium


def test_default_limits_leave_a_normal_run_alone():
    """With the default limits a normal run comes to its equilibrium without a safe stop."""
    system = InProcessSystem(resolve_config("planar3r", q_start=(0.55, -1.2, 0.6)))
    system.run(1500)
    assert system.plant.snapshot()["safe_stop"] is None
    assert np.allclose(system.sim.sense()[0], (0.5, -1.2, 0.6), atol=0.01)


def test_violation_names_the_fastest_joint_relative_to_its_limit():
    """A violation names the joint fastest relative to its own limit, at its step; none within the limits is none."""
    v = velocity_violation(7, np.array([1.0, -2.9, 0.5]), np.array([0.8, 3.0, 0.4]))
    assert v is not None and v.joint == 0 and v.k == 7  # 1.0/0.8 beats 0.5/0.4; joint 1 is within
    assert velocity_violation(0, np.array([0.1, 0.1]), np.array([1.0, 1.0])) is None


@pytest.mark.parametrize(
    "field",
    ["torque_rate_limit_nm_per_s", "velocity_limit_scale", "peer_timeout_s", "cmd_timeout_s", "brake_release_s"],
)
def test_limits_must_be_positive(field):
    """Each safety limit that is not positive is refused, naming the field."""
    with pytest.raises(ConfigError, match=field):
        resolve_config("planar3r", **{field: -1.0})


PANDA_LIMITS = (
    (-2.8973, 2.8973),
    (-1.7628, 1.7628),
    (-2.8973, 2.8973),
    (-3.0718, -0.0698),
    (-2.8973, 2.8973),
    (-0.0175, 3.7525),
    (-2.8973, 2.8973),
)


def test_panda_models_the_published_joint_limits():
    """The panda's model has Franka's published joint limits, each joint limited; the planar arm has none."""
    import mujoco

    from dicontrol.model.mujoco_model import model_facts
    from dicontrol.model.robots import get_robot

    spec = get_robot("panda")
    assert model_facts(spec).joint_limits == PANDA_LIMITS
    m = mujoco.MjModel.from_xml_path(str(spec.model_path))
    assert np.allclose(m.jnt_range, PANDA_LIMITS) and m.jnt_limited.all()
    assert model_facts(get_robot("planar3r")).joint_limits == (None, None, None)


def test_end_stop_holds_the_joint_and_is_not_in_the_torque_reading():
    """Joint 4 driven into its upper stop: the stop holds it there, and the sensor reads the actuator's torque."""
    from plant.simulation import ArmSimulation

    sim = ArmSimulation(resolve_config("panda", q0=(0.1, -0.3, 0.2, -0.3, 0.3, 2.0, 0.5)))
    u = sim.gravity()
    u[3] += 15.0  # N m towards the stop at -0.0698 rad
    for _ in range(1500):
        sim.step(u)
    q, dq, tau = sim.sense()
    assert abs(q[3] - (-0.0698)) < 0.01 and abs(dq[3]) < 0.05  # held at the stop (the other joints drift)
    stop_force = sim.data.qfrc_constraint[3] - sim.friction()[3]
    assert stop_force < -3.0  # the end stop pushes back
    assert abs(tau[3] - sim.data.qfrc_actuator[3] - sim.data.qfrc_passive[3]) < 0.35  # friction at most


def test_agents_keep_the_equilibrium_inside_the_limits():
    """An equilibrium 0.05 rad from joint 1's limit (2.8973 rad) is held 0.1 rad inside it instead."""
    q0 = (2.85, -0.3, 0.2, -2.2, 0.3, 2.0, 0.5)
    system = InProcessSystem(resolve_config("panda", q0=q0, q_start=(2.6, -0.3, 0.2, -2.2, 0.3, 2.0, 0.5)))
    system.run(2000)
    q = system.sim.sense()[0]
    assert abs(q[0] - (2.8973 - 0.1)) < 0.01
    assert np.allclose(q[1:], q0[1:], atol=0.02)
    assert system.plant.snapshot()["safe_stop"] is None


def test_optimize_posture_stays_inside_the_limits():
    """The optimized panda posture stays within the joint limits, and a start that cannot is refused naming them."""
    from dicontrol.model.arm_model import ArmModel
    from dicontrol.model.robots import get_robot
    from orchestrator.posture import optimize_posture, within_limits

    spec = get_robot("panda")
    choice = optimize_posture(ArmModel(spec), np.array(spec.q0), spec.stiffness, samples=201)
    assert within_limits(choice.q_after, PANDA_LIMITS)
    with pytest.raises(ConfigError, match="joint limits"):
        optimize_posture(ArmModel(spec), np.array((0.1, -0.3, 0.2, -0.1, 0.3, 2.0, 0.5)), spec.stiffness)


def _stiffness_in_use_after_set(alpha, steps=1500):
    """Joint 0's own stiffness in use per step, when dic set doubles every task stiffness at step 300."""
    import msgpack

    system = InProcessSystem(resolve_config("planar3r", set_filter_per_step=alpha))
    agent = system.agents[0]
    trace = []
    for k in range(steps):
        if k == 300:
            request = {"stiffness": [2 * s for s in system.cfg.stiffness]}
            reply = msgpack.unpackb(system.orchestrator._on_set("set", msgpack.packb(request))[0][1])
            assert reply["ok"], reply
        system.step()
        trace.append(agent.core.in_use[0][0])
    return np.array(trace), agent


def test_set_changes_are_reached_by_the_first_order_filter():
    """A set change is reached through the first-order filter: 0.5 % of the way a step, about 63 % after 200 steps."""
    trace, agent = _stiffness_in_use_after_set(0.005)
    before, after = trace[299], agent.core.row.stiffness_row[0]
    assert after > 1.5 * before  # the change did arrive (the row in force has the new stiffness)
    change = np.flatnonzero(np.abs(np.diff(trace)) > 1e-12)
    first = change[0] + 1  # the step the new row came into force
    steps = np.abs(np.diff(trace[first - 1 : first + 200]))
    # each step covers 0.5 % of what is left (up to the schedule's own small posture updates)
    assert steps.max() < 0.006 * abs(after - before)
    # after 1/a = 200 steps about 63 % of the way (1 - e^-1)
    reached = (trace[first + 199] - before) / (after - before)
    assert 0.55 < reached < 0.72


def test_set_filter_of_one_changes_at_once():
    """With a set filter of one, a set change takes effect in a single step."""
    trace, agent = _stiffness_in_use_after_set(1.0)
    jumps = np.abs(np.diff(trace))
    big = jumps.max()
    assert big > 0.9 * abs(agent.core.row.stiffness_row[0] - trace[299])  # one step did nearly all of it
