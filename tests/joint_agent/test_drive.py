"""The drive split (--pd-loop drive): the drive's law, its wire message, and the in-process arm on it."""

import msgpack
import numpy as np
import pytest

from dicontrol.common.errors import WireError
from dicontrol.launch.in_process import InProcessSystem
from dicontrol.protocol.wire import PROTOCOL_VERSION, DriveCommand, decode_drive, encode_drive
from joint_agent.control_law import impedance_torque, limit_torque, torque_loop
from joint_agent.drive import LIMIT_MARGIN, Drive, DriveParams, setpoint
from orchestrator.resolve import resolve_config


def _params(limits=None, rate_step=None):
    return DriveParams(
        dt=1e-3,
        u_max=50.0,
        torque_kp=2.0,
        torque_ki_per_s=1000.0,
        rate_step=rate_step,
        limits=limits,
        limit_stiffness=500.0,
    )


def test_the_drive_computes_the_rows_diagonal_plus_the_feed_forward_through_the_torque_loop():
    """u = torque_loop(K_ii (q_d - q) + B_ii (dq_d - dq) + tau_ff): the agent's law with the off-diagonal in tau_ff."""
    k_row, b_row = (3.0, 40.0, -7.0), (0.5, 2.0, 0.1)
    q_d, q, dq, dq_d = (0.1, 0.2, 0.3), (0.15, 0.1, 0.2), (0.4, -0.2, 0.1), (0.0, 0.3, 0.0)
    full = impedance_torque(1, k_row, b_row, q_d, q, dq, True, dq_d)
    diag = impedance_torque(1, k_row, b_row, q_d, q, dq, False, dq_d)
    drive = Drive(_params())
    cmd = DriveCommand(7, 0.007, q_d[1], dq_d[1], k_row[1], b_row[1], full - diag + 1.5)
    u = drive.step(cmd, 7, q[1], dq[1], 2.0, braked=False)
    assert u == pytest.approx(torque_loop(full + 1.5, 2.0, 0.0, 1e-3, 2.0, 1000.0, 50.0).u)
    assert drive.last_tau_d == pytest.approx(full + 1.5)


def test_the_set_point_moves_at_its_velocity_and_stays_inside_the_limits():
    """q_set(k) = q_set + dq_set (k - k_cmd) dt, clamped LIMIT_MARGIN inside the joint's range."""
    cmd = DriveCommand(100, 0.1, 0.5, 2.0, 10.0, 1.0, 0.0)
    assert setpoint(cmd, 105, 1e-3, None) == pytest.approx(0.51)
    assert setpoint(cmd, 95, 1e-3, None) == pytest.approx(0.49)  # a command filed for its step ahead
    assert setpoint(cmd, 400, 1e-3, (-1.0, 1.0)) == pytest.approx(1.0 - LIMIT_MARGIN)


def test_the_drive_rate_limits_pushes_back_at_its_limits_and_holds_no_integral_when_braked():
    """The torque-rate limit, the joint-limit spring and the brake rule are the drive's, as they were the agent's."""
    drive = Drive(_params(limits=(-1.0, 1.0), rate_step=1.0))
    hold = DriveCommand(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    drive.step(hold, 0, 0.0, 0.0, 0.0, braked=False)
    beyond = 1.0 - LIMIT_MARGIN + 0.05
    for k in range(1, 40):
        drive.step(hold, k, beyond, 0.0, 0.0, braked=False)
    assert drive.last_tau_d == pytest.approx(limit_torque(beyond, (-1.0, 1.0), LIMIT_MARGIN, 500.0))
    first = Drive(_params(rate_step=1.0))
    first.step(DriveCommand(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0, 0.0, 0.0, 0.0, braked=False)
    first.step(DriveCommand(1, 0.0, 0.0, 0.0, 0.0, 0.0, 30.0), 1, 0.0, 0.0, 0.0, braked=False)
    assert first.last_tau_d == 1.0  # 30 N m asked, 1 N m per step allowed
    assert first.integral != 0.0
    u = first.step(DriveCommand(2, 0.0, 0.0, 0.0, 0.0, 0.0, 30.0), 2, 0.0, 0.0, 0.0, braked=True)
    assert first.integral == 0.0 and u == 2.0


def test_a_drive_command_round_trips_and_every_malformed_one_is_refused_with_its_reason():
    """encode/decode are inverse; non-finite, negative gains, out-of-bound set-points or torques are refused."""
    cmd = DriveCommand(120, 0.12, 0.4, -0.1, 250.0, 12.0, -3.5)
    assert decode_drive(encode_drive(cmd), 80.0) == cmd
    bad = {
        "kp=-1": DriveCommand(1, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0),
        "kd=2e+06": DriveCommand(1, 0.0, 0.0, 0.0, 0.0, 2e6, 0.0),
        "tau_ff=90": DriveCommand(1, 0.0, 0.0, 0.0, 0.0, 0.0, 90.0),
        "q_set=1000": DriveCommand(1, 0.0, 1000.0, 0.0, 0.0, 0.0, 0.0),
        "kp must be finite": DriveCommand(1, 0.0, 0.0, 0.0, float("nan"), 0.0, 0.0),
    }
    for reason, c in bad.items():
        with pytest.raises(WireError, match=reason.replace("+", r"\+")):
            decode_drive(encode_drive(c), 80.0)
    with pytest.raises(WireError, match="drive must be an array of 8"):
        decode_drive(msgpack.packb([PROTOCOL_VERSION, 1, 0.0, 0.0]), 80.0)


def _static_displacement(pd_loop, decoupler=True):
    cfg = resolve_config("planar3r", pd_loop=pd_loop, decoupler=decoupler)
    system = InProcessSystem(cfg)
    system.run(200)
    start, _ = system.sim.ee_pose()
    system.sim.set_wrench(np.array([2.0, 0.0, 0.0]), np.zeros(3))
    system.run(2500)
    end, _ = system.sim.ee_pose()
    return system, cfg, end - start


def test_the_arm_on_its_drives_holds_the_same_stiffness_as_on_its_agents():
    """planar3r, 2 N along x: drive and agent splits give the same tip displacement (within 0.5 %), about F/K_x,
    and without the decoupler the same wrong one; every drive command was on time, one per decoupler period."""
    drive, cfg, d_drive = _static_displacement("drive")
    _, _, d_agent = _static_displacement("agent")
    assert abs(d_drive[0] - d_agent[0]) < 0.005 * abs(d_agent[0])
    assert d_drive[0] == pytest.approx(2.0 / cfg.stiffness[0], rel=0.03)
    _, _, pd_drive = _static_displacement("drive", decoupler=False)
    _, _, pd_agent = _static_displacement("agent", decoupler=False)
    assert np.allclose(pd_drive, pd_agent, atol=2e-5) and abs(pd_drive[2]) > 5 * abs(d_drive[2])
    assert drive.plant.late_commands == [0, 0, 0]
    assert drive.plant.command_periods == [270, 270, 270]
    assert all(a.steps == 270 for a in drive.agents)


def test_a_burst_of_drive_commands_after_the_plant_was_late_keeps_only_the_newest_due_one():
    """Real time: a plant that woke late integrates several periods without hearing the agents, then receives
    their commands at once; of those already due only the newest is kept (nothing refused), the next waits."""
    from dicontrol.bus.interface import Message
    from dicontrol.protocol.wire import encode_drive

    system = InProcessSystem(resolve_config("planar3r", pd_loop="drive"))
    system.run(100)
    plant = system.plant
    for _ in range(30):  # catching up: no message is handled meanwhile
        plant.integrate()
    assert plant.k == 130 and plant.u_step[0] == 100  # the last command it had heard of
    key = plant.keys.drive(0)
    for stamp in (120, 130, 125, 140, 150):
        cmd = DriveCommand(stamp, stamp / 1000, 0.5, 0.0, 10.0, 1.0, 0.0)
        assert plant._on_drive(Message(key, encode_drive(cmd), stamp)) is (stamp <= 140)
    assert sorted(plant.drive_pending[0]) == [130, 140]  # the newest due and the next period's
    assert plant.rejections.counts[key] == 1  # 150: more than a period ahead
    plant.integrate()
    assert plant.u_step[0] == 130 and sorted(plant.drive_pending[0]) == [140]


def test_a_short_drive_lead_applies_each_command_that_many_steps_after_its_sensing():
    """--drive-lead 3: the command computed from the sensing of step 10m applies from 10m + 3, on time, and the
    plant counts its periods from there; a lead outside 1..R is refused."""
    from dicontrol.common.errors import ConfigError

    system = InProcessSystem(resolve_config("planar3r", pd_loop="drive", drive_lead_steps=3))
    in_force = []
    for _ in range(40):
        system.step()
        in_force.append(system.plant.u_step[0])
    # after step k is integrated, the command in force was stamped 0 (the bootstrap), then 3, 13, 23, 33
    assert in_force[:3] == [0, 0, 0] and in_force[3:13] == [3] * 10 and in_force[13:23] == [13] * 10
    assert system.plant.late_commands == [0, 0, 0] and system.plant.command_periods == [4, 4, 4]
    for bad in (0, 11, True):
        with pytest.raises(ConfigError, match="drive_lead_steps must be an integer from 1 to the decoupler period"):
            resolve_config("planar3r", pd_loop="drive", drive_lead_steps=bad)
    with pytest.raises(ConfigError, match="it needs pd_loop drive"):
        resolve_config("planar3r", drive_lead_steps=3)


def test_a_drive_command_whose_own_step_is_not_its_stamps_is_refused_and_held_ones_are_rebased():
    """The set-point moves from the command's own step: one stamped far from it is refused with the reason;
    an agent holding its last command (its sensing lost) sends it again moved to the step it now applies at,
    so that nothing it sends is refused; a plant back after one died makes it stamp the start again."""
    from dicontrol.bus.interface import Message
    from dicontrol.config.impairments import parse_rule
    from dicontrol.protocol.wire import encode_drive

    system = InProcessSystem(
        resolve_config("planar3r", pd_loop="drive", seed=3, impairments=(parse_rule("sense:0:loss=30%").to_dict(),))
    )
    system.run(400)
    agent0, plant = system.agents[0], system.plant
    assert agent0.held_commands > 5 and not plant.rejections.counts  # held ones went out, none refused
    key = plant.keys.drive(0)
    bad = DriveCommand(0, 0.0, 0.5, 2.0, 10.0, 1.0, 0.0)  # computed for step 0, stamped 405
    assert plant._on_drive(Message(key, encode_drive(bad), plant.k + 5)) is False
    assert "computed for step 0 stamped" in plant.rejections.last_reason[key]
    agent0._on_alive(agent0.keys.alive("plant"), False, 0.0)
    agent0._on_alive(agent0.keys.alive("plant"), True, 0.0)
    assert agent0.drive_stamp is None


def _step_rms(**overrides):
    """planar3r in-process: RMS(x - eq. 24) over 2 s of a 1 cm step along x, relative to the 1 cm."""
    from coupler.impedance import cartesian_inertia
    from coupler.step_response import model_step_response
    from coupler.task_space import task_to_wrench
    from dicontrol.model.arm_model import ArmModel
    from dicontrol.model.robots import get_robot

    cfg = resolve_config("planar3r", **overrides)
    spec = get_robot("planar3r")
    model = ArmModel(spec)
    q0 = np.array(cfg.start_posture)
    D_x = cartesian_inertia(model.task_jacobian(q0), model.mass_matrix(q0))
    system = InProcessSystem(cfg)
    system.run(1000)
    base = model.task_pose(system.sim.data.qpos.copy())
    force = np.zeros(len(spec.task))
    force[0] = cfg.stiffness[0] * 0.01
    w = task_to_wrench(spec.task, force)
    system.sim.set_wrench(w[:3], w[3:])
    x = []
    for _ in range(2000):
        system.step()
        x.append(model.task_pose(system.sim.data.qpos.copy())[0] - base[0])
    t = np.arange(1, 2001) * cfg.dt
    theory = model_step_response(D_x, np.diag(cfg.damping), np.diag(cfg.stiffness), force, t)[:, 0]
    return float(np.sqrt(np.mean((np.array(x) - theory) ** 2)) / 0.01)


def test_on_its_drives_with_second_order_peers_the_arm_follows_eq_24_within_the_papers_3_percent():
    """The drive holds each command's feed-forward for a period, so the agent carries its peers to the middle
    of that period: with --peer-hold second the step response is within 3 % of eq. 24 (4.1 % when carried
    only to the period's start), at the paper's 100 Hz and the default lead of a whole period."""
    assert _step_rms(pd_loop="drive", peer_hold="second") < 0.03
