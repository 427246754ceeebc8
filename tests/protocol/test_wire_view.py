"""The readable view of every message: each kind through its validating decoder, refusals shown with the
reason, nothing dropped."""

import base64

import pytest

from dicontrol.protocol import wire
from dicontrol.protocol.wire_view import kind_of, view

ROW = wire.GainRow(
    version=3,
    k_apply=10,
    t_apply=0.01,
    joint=1,
    stiffness_row=(1.0, 200.0),
    damping_row=(0.5, 20.0),
    q_d=(0.1, 0.2),
    decoupler=True,
    dq_d=(0.0, 0.0),
)


@pytest.mark.parametrize(
    "key, payload, message",
    [
        (
            "dic/arm/joint/0/sense",
            wire.encode_sense(wire.Sense(5, 0.005, 0.1, 0.2, 3.0)),
            {"k": 5, "t": 0.005, "q": 0.1, "dq": 0.2, "tau": 3.0, "brake": False},
        ),
        ("dic/a2/joint/3/cmd", wire.encode_command(wire.Command(7, 0.007, -2.5)), {"k": 7, "t": 0.007, "u": -2.5}),
        (
            "dic/arm/joint/1/basis_angle",
            wire.encode_angle(wire.Angle(9, 0.009, 0.3, 0.0)),
            {"k": 9, "t": 0.009, "q": 0.3, "dq": 0.0, "ddq": 0.0},
        ),
        (
            "dic/arm/plant/wrench",
            wire.encode_wrench(wire.Wrench((1.0, 0.0, 0.0), (0.0, 0.0, 0.5))),
            {"force": [1.0, 0.0, 0.0], "torque": [0.0, 0.0, 0.5]},
        ),
        (
            "dic/arm/plant/wrench",
            wire.encode_wrench(wire.Wrench((1.0, 0.0, 0.0), (0.0, 0.0, 0.5), 120)),
            {"force": [1.0, 0.0, 0.0], "torque": [0.0, 0.0, 0.5], "k": 120},
        ),
        ("dic/arm/plant/step_limit", wire.encode_step_limit(wire.StepLimit(300, 120)), {"through": 300, "push_k": 120}),
        (
            "dic/arm/orchestrator/set",
            wire.encode_map({"decoupler": False, "at_k": 40}),
            {"decoupler": False, "at_k": 40},
        ),
        (
            "dic/arm/plant/state",
            wire.encode_state(1, 0.001, [0.1, 0.2], [0.0, 0.0], [0.0] * 6),
            {"k": 1, "t": 0.001, "q": [0.1, 0.2], "dq": [0.0, 0.0], "wrench": [0.0] * 6},
        ),
        ("dic/arm/orchestrator/set", wire.encode_map({"decoupler": False}), {"decoupler": False}),
        (
            "dic/arm/joint/2/external_torque",
            wire.encode_external_torque(wire.ExternalTorque(10, 0.01, 0.4, -1.5)),
            {"k": 10, "t": 0.01, "q": 0.4, "tau": -1.5},
        ),
        (
            "dic/arm/plant/contact",
            wire.encode_contact(wire.ContactState(4, 0.004, (-4.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0002,), 1)),
            {
                "k": 4,
                "t": 0.004,
                "force": [-4.0, 0.0, 0.0],
                "torque": [0.0, 0.0, 0.0],
                "penetration": [0.0002],
                "contacts": 1,
            },
        ),
        (
            "dic/arm/orchestrator/wrench_estimate",
            wire.encode_wrench_estimate(wire.WrenchEstimate(20, 0.02, (1.0, 2.0, 3.0), (0.0, 0.0, 0.1))),
            {"k": 20, "t": 0.02, "force": [1.0, 2.0, 3.0], "torque": [0.0, 0.0, 0.1]},
        ),
        ("dic/arm/orchestrator/set", wire.encode_map({"ok": False, "error": "no"}), {"ok": False, "error": "no"}),
        ("dic/arm/log/plant", wire.encode_map({"level": "INFO", "message": "hi"}), {"level": "INFO", "message": "hi"}),
    ],
)
def test_each_kind_is_shown_as_its_decoder_reads_it(key, payload, message):
    """Each kind of message is shown as its validating decoder reads it, under its kind, with nothing refused."""
    shown = view(key, payload)
    assert shown["message"] == message and "refused" not in shown
    assert shown["kind"] == kind_of(key)[1]


def test_a_gain_row_is_read_for_the_arm_it_carries():
    """A gain row is shown for the joint it carries, and refused on another joint's key as that agent refuses it."""
    shown = view("dic/arm/joint/1/gains", wire.encode_gains(ROW))
    assert shown["joint"] == 1 and shown["message"]["stiffness_row"] == [1.0, 200.0]
    # the row of joint 1 heard on joint 0's key: refused, as agent 0 refuses it
    wrong = view("dic/arm/joint/0/gains", wire.encode_gains(ROW))
    assert wrong["refused"] == "gains for joint 1 received by joint 0"


@pytest.mark.parametrize(
    "key, payload, reason",
    [
        ("dic/arm/joint/0/sense", b"\xc1", "not valid msgpack"),
        ("dic/arm/joint/0/angle", wire.encode_command(wire.Command(1, 0.0, 1.0)), "angle must be an array of 6"),
        ("dic/arm/joint/0/cmd", wire._pack([wire.PROTOCOL_VERSION, 1, 0.0, float("nan")]), "u must be finite"),
        ("dic/arm/plant/nothing", wire.encode_map({}), "'plant/nothing' is not a kind of dic message"),
        ("elsewhere/x", b"abc", "not a dic key"),
    ],
)
def test_what_a_decoder_refuses_is_shown_with_the_reason_and_its_bytes(key, payload, reason):
    """A message its decoder refuses is shown with the reason and its bytes in base64, and no decoded message."""
    shown = view(key, payload)
    assert reason in shown["refused"] and "message" not in shown
    assert base64.b64decode(shown["base64"]) == payload
