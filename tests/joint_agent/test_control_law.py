"""The per-joint control law and the agent's lockstep rules, without any bus."""

import numpy as np
import pytest

from dicontrol.protocol.wire import Angle, GainRow, Sense
from joint_agent.agent_core import AgentCore, PeerEvent
from joint_agent.control_law import filtered_acceleration, impedance_torque, inertia_torque, torque_loop
from orchestrator.resolve import resolve_config


def test_impedance_torque_is_the_row_of_z_theta():
    """With the decoupler the torque is row_i . (q_d - q) - row_i . dq; without, only the diagonal."""
    rng = np.random.default_rng(2)
    k, b = rng.normal(size=3), rng.normal(size=3)
    q_d, q, dq = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    full = impedance_torque(1, k, b, q_d, q, dq, True)
    assert full == pytest.approx(k @ (q_d - q) - b @ dq)
    diag = impedance_torque(1, k, b, q_d, q, dq, False)
    assert diag == pytest.approx(k[1] * (q_d[1] - q[1]) - b[1] * dq[1])


def test_torque_loop_integrates_out_a_constant_friction():
    """Against a 2 ms lagged actuator losing 0.4 N m, the measured torque converges to the command."""
    integral, tau_act, tau_meas = 0.0, 0.0, 0.0
    alpha = 1 - np.exp(-1e-3 / 2e-3)  # the plant's first-order actuator lag, sampled at 1 kHz
    for _ in range(2000):
        u, integral = torque_loop(5.0, tau_meas, integral, 1e-3, 2.0, 1000.0, 80.0)
        tau_act += alpha * (u - tau_act)
        tau_meas = tau_act - 0.4
    assert tau_meas == pytest.approx(5.0, abs=1e-6)


def test_torque_loop_saturates_without_winding_up():
    """A command beyond the limit gives u = limit and leaves the integral where it was."""
    u, integral = torque_loop(100.0, 0.0, 0.01, 1e-3, 1.0, 150.0, 20.0)
    assert u == 20.0 and integral == 0.01


def _core(joint=0, **kw):
    cfg = resolve_config("planar3r", **kw)
    return cfg, AgentCore(cfg, joint, lambda q: 0.0, 80.0)


def _row(cfg, version, k_apply, joint=0):
    return GainRow(
        version, k_apply, k_apply * cfg.dt, joint, (10.0, 1.0, 1.0), (1.0, 0.1, 0.1), cfg.q0, True, (0.0, 0.0, 0.0)
    )


def test_agent_needs_its_row_and_its_peers_samples_by_step():
    """Step 0 needs a row; step 1 needs peers' step-0 angles; step 100 needs the row applying at 100."""
    cfg, core = _core()
    assert [n.kind for n in core.needs(0)] == ["gains"]
    core.offer_row(_row(cfg, 1, 0))
    assert core.needs(0) == []
    assert {(n.kind, n.joint, n.step) for n in core.needs(1)} == {("angle", 1, 0), ("angle", 2, 0)}
    core.offer_angle(1, Angle(0, 0.0, -1.2, 0.0))
    core.offer_angle(2, Angle(0, 0.0, 0.6, 0.0))
    assert core.needs(1) == []
    assert core.needs(5) == []
    # step 100 needs the row applying at 100 and the peers' newest scheduled samples (step 90)
    assert {(n.kind, n.step) for n in core.needs(100)} == {("gains", 100 - cfg.schedule_lead_steps), ("angle", 90)}
    core.offer_row(_row(cfg, 2, 100))
    core.offer_angle(1, Angle(90, 0.09, -1.2, 0.0))
    core.offer_angle(2, Angle(90, 0.09, 0.6, 0.0))
    assert core.needs(100) == []


def test_agent_uses_peer_values_only_from_the_refresh_step():
    """A peer sample from a later step is not used before its refresh step (determinism)."""
    cfg, core = _core()
    core.offer_row(_row(cfg, 1, 0))
    core.step(Sense(0, 0.0, cfg.q0[0], 0.0, 0.0))
    core.offer_angle(1, Angle(0, 0.0, -1.0, 0.0))
    core.offer_angle(2, Angle(0, 0.0, 0.6, 0.0))
    core.offer_angle(1, Angle(10, 0.01, -0.5, 0.0))  # early arrival for the refresh at step 11
    core.offer_angle(2, Angle(10, 0.01, 0.6, 0.0))
    core.step(Sense(1, 0.001, cfg.q0[0], 0.0, 0.0))
    assert core.q[1] == -1.0
    for k in range(2, 11):
        core.step(Sense(k, k * 1e-3, cfg.q0[0], 0.0, 0.0))
    assert core.q[1] == -1.0
    core.step(Sense(11, 0.011, cfg.q0[0], 0.0, 0.0))
    assert core.q[1] == -0.5


def test_old_rows_are_ignored_but_a_restarted_orchestrator_is_followed():
    """A row not after the one in force is dropped; a later step's row counts even with a lower version."""
    cfg, core = _core()
    core.offer_row(_row(cfg, 5, 0))
    core.step(Sense(0, 0.0, cfg.q0[0], 0.0, 0.0))
    core.offer_row(_row(cfg, 4, 0))
    assert core.pending == []
    core.offer_row(_row(cfg, 1, 100))  # the orchestrator restarted and counts from 1 again
    assert [n.kind for n in core.needs(100) if n.kind == "gains"] == []


def test_a_moving_equilibrium_is_carried_forward_and_damped_relative_to():
    """With dq_d the spring pulls towards q_d + dq_d t, and the damper acts on dq - dq_d."""
    from joint_agent.control_law import moving_equilibrium

    k, b = np.array([10.0, 1.0]), np.array([2.0, 0.5])
    dq = np.array([0.3, 0.1])
    assert impedance_torque(0, k, b, np.zeros(2), np.zeros(2), dq, True, dq) == pytest.approx(0.0)
    assert impedance_torque(0, k, b, np.zeros(2), np.zeros(2), dq, True) == pytest.approx(-(2.0 * 0.3 + 0.5 * 0.1))
    assert moving_equilibrium([0.5, -1.0], [0.5, 0.0], 0.02) == pytest.approx([0.51, -1.0])


def test_inertia_torque_is_the_row_times_the_accelerations():
    """-M_ii a_i alone without the decoupler; the whole row with it."""
    row, ddq = (0.5, 2.0, -0.25), (4.0, 1.0, 2.0)
    assert inertia_torque(1, row, ddq, decoupler=False) == -2.0
    assert inertia_torque(1, row, ddq, decoupler=True) == pytest.approx(-(0.5 * 4.0 + 2.0 * 1.0 - 0.25 * 2.0))


def test_acceleration_estimate_follows_a_constant_acceleration():
    """The filtered backward difference of a velocity ramp settles on its slope, lagging by the filter."""
    dt, a_true, est = 1e-3, 3.0, 0.0
    trace = []
    for k in range(1, 40):
        est = filtered_acceleration(est, a_true * k * dt, a_true * (k - 1) * dt, dt, 0.002)
        trace.append(est)
    assert trace[-1] == pytest.approx(a_true, rel=1e-4)
    assert trace[0] == pytest.approx(a_true / 3)  # dt / (tau + dt) of the first difference


@pytest.mark.parametrize(
    "hold, q_expected, dq_expected",
    [
        ("zero", -1.0, 2.0),
        ("first", -1.0 + 2.0 * 0.005, 2.0),
        ("second", -1.0 + 2.0 * 0.005 + 0.5 * 40.0 * 0.005**2, 2.0 + 40.0 * 0.005),
    ],
)
def test_peer_hold_fills_in_between_refreshes(hold, q_expected, dq_expected):
    """Five steps after the refresh of a step-0 sample (q, dq, ddq) = (-1, 2, 40), per hold."""
    cfg, core = _core(peer_hold=hold)
    core.offer_row(_row(cfg, 1, 0))
    core.step(Sense(0, 0.0, cfg.q0[0], 0.0, 0.0))
    core.offer_angle(1, Angle(0, 0.0, -1.0, 2.0, 40.0))
    core.offer_angle(2, Angle(0, 0.0, 0.6, 0.0, 0.0))
    for k in range(1, 6):
        core.step(Sense(k, k * 1e-3, cfg.q0[0], 0.0, 0.0))
    assert core.q[1] == pytest.approx(q_expected, abs=1e-12)
    assert core.dq[1] == pytest.approx(dq_expected, abs=1e-12)


def test_extrapolation_stops_when_a_peer_sample_is_missing():
    """A stale sample is carried forward at most R + L steps, not without end, and counted."""
    cfg, core = _core(peer_hold="second")
    core.offer_row(_row(cfg, 1, 0))
    core.step(Sense(0, 0.0, cfg.q0[0], 0.0, 0.0))
    core.offer_angle(1, Angle(0, 0.0, -1.0, 2.0, 40.0))
    core.offer_angle(2, Angle(0, 0.0, 0.6, 0.0, 0.0))
    timeout = core.peer_timeout_steps
    for k in range(1, timeout + 1):  # peer 1 never sends again
        core.step(Sense(k, k * 1e-3, cfg.q0[0], 0.0, 0.0))
    age = (cfg.decoupler_period_steps + cfg.peer_latency_steps) * cfg.dt
    assert core.q[1] == pytest.approx(-1.0 + 2.0 * age + 0.5 * 40.0 * age**2)
    assert core.stale_peer_steps > 0
    assert core.dropped == {} and core.dropped_peer_steps[1] == 0


def test_a_peer_silent_beyond_the_timeout_is_dropped_and_taken_back_when_it_sends_again():
    """Older than the peer timeout, a peer's terms are dropped (its angle taken at the equilibrium);
    a newer sample restores them."""
    cfg, core = _core()
    core.offer_row(_row(cfg, 1, 0))
    core.step(Sense(0, 0.0, cfg.q0[0], 0.0, 0.0))
    core.offer_angle(1, Angle(0, 0.0, -1.0, 2.0, 0.0))
    core.offer_angle(2, Angle(0, 0.0, 0.6, 0.0, 0.0))
    timeout = core.peer_timeout_steps
    assert timeout == round(cfg.peer_timeout_s / cfg.dt)
    R = cfg.decoupler_period_steps
    for k in range(1, timeout + 6):
        if k % R == 0:
            core.offer_angle(2, Angle(k, k * 1e-3, 0.6, 0.0, 0.0))  # peer 2 goes on, peer 1 is silent
        core.step(Sense(k, k * 1e-3, cfg.q0[0], 0.0, 0.0))
    assert core.dropped == {1: "stale"}
    assert core.q[1] == cfg.q0[1] and core.dq[1] == 0.0
    assert core.dropped_peer_steps == {1: 5, 2: 0}
    assert [(e.k, e.peer, e.dropped, e.reason) for e in core.peer_events] == [(timeout + 1, 1, True, "stale")]
    k = timeout + 6
    core.offer_angle(1, Angle(k - 1, (k - 1) * 1e-3, -0.9, 0.0, 0.0))
    core.step(Sense(k, k * 1e-3, cfg.q0[0], 0.0, 0.0))
    assert core.dropped == {} and core.q[1] == -0.9
    assert core.peer_events[-1] == PeerEvent(k, 1, False, "stale")


def test_a_vanished_token_drops_a_peer_at_once_until_it_sends_a_newer_sample():
    """A peer whose token vanishes is dropped at once, and taken back only on a sample sent after the drop."""
    cfg, core = _core()
    core.offer_row(_row(cfg, 1, 0))
    core.step(Sense(0, 0.0, cfg.q0[0], 0.0, 0.0))
    core.offer_angle(1, Angle(0, 0.0, -1.0, 0.0, 0.0))
    core.offer_angle(2, Angle(0, 0.0, 0.6, 0.0, 0.0))
    core.step(Sense(1, 1e-3, cfg.q0[0], 0.0, 0.0))
    assert core.q[1] == -1.0
    core.peer_token(1, False)
    core.step(Sense(2, 2e-3, cfg.q0[0], 0.0, 0.0))
    assert core.dropped == {1: "token"} and core.q[1] == cfg.q0[1]
    core.peer_token(1, True)  # back, but nothing sent since: still dropped
    core.offer_angle(1, Angle(1, 1e-3, -1.0, 0.0, 0.0))  # sent before the loss was seen: not enough
    core.step(Sense(3, 3e-3, cfg.q0[0], 0.0, 0.0))
    assert core.dropped == {1: "token"}
    core.offer_angle(1, Angle(3, 3e-3, -0.8, 0.0, 0.0))
    core.step(Sense(4, 4e-3, cfg.q0[0], 0.0, 0.0))
    assert core.dropped == {} and core.q[1] == -0.8


def test_while_the_plant_brakes_nothing_winds_up():
    """Sensing flagged brake: no torque-loop integral builds up, and the command is the desired torque alone
    (what the plant applies first after the release, before the agent hears of it)."""
    cfg, core = _core()
    core.offer_row(_row(cfg, 1, 0))
    for k in range(50):
        cmd = core.step(Sense(k, k * 1e-3, cfg.q0[0] + 0.3, 0.0, 2.0, brake=True))
        assert cmd.u == core.last_tau_cmd
    assert core.integral == 0.0 and core.braked_steps == 50
    assert core.last_tau_cmd == pytest.approx(-10.0 * 0.3)  # the spring's pull, reached through the rate limit
    core.step(Sense(50, 0.05, cfg.q0[0] + 0.3, 0.0, 2.0))
    assert core.integral != 0.0  # released: the torque loop runs again
