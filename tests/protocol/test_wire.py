"""Codec round trips, and every malformed message is refused with a reason."""

import math

import msgpack
import pytest

from dicontrol.common.errors import WireError
from dicontrol.protocol.wire import (
    PROTOCOL_VERSION,
    Angle,
    Command,
    GainRow,
    Sense,
    Wrench,
    decode_angle,
    decode_command,
    decode_ee,
    decode_gains,
    decode_sense,
    decode_set_request,
    decode_state,
    decode_wrench,
    encode_angle,
    encode_command,
    encode_ee,
    encode_gains,
    encode_sense,
    encode_state,
    encode_wrench,
)

ROW = GainRow(
    3, 200, 0.2, 1, (1.0, 2.0, -0.5), (0.1, 0.2, 0.0), (0.5, -1.2, 0.6), True, (0.0, 0.01, 0.0), (0.01, 0.3, -0.02)
)


def test_round_trips():
    """Each message decodes to what was encoded."""
    s = Sense(7, 0.007, 0.5, -0.1, 2.5)
    assert decode_sense(encode_sense(s)) == s
    braked = Sense(7, 0.007, 0.5, -0.1, 2.5, brake=True)
    assert decode_sense(encode_sense(braked)) == braked
    c = Command(7, 0.007, -3.25)
    assert decode_command(encode_command(c), 100.0) == c
    a = Angle(10, 0.01, 0.3, 0.0, -2.5)
    assert decode_angle(encode_angle(a)) == a
    assert decode_gains(encode_gains(ROW), 3, 1) == ROW
    w = Wrench((1.0, 0.0, -2.0), (0.0, 0.5, 0.0))
    assert decode_wrench(encode_wrench(w), 100.0, 10.0) == w
    st = decode_state(encode_state(5, 0.005, [0.1, 0.2], [0.0, 0.0], [0.0] * 6), 2)
    assert st.k == 5 and st.q == (0.1, 0.2)
    ee = decode_ee(encode_ee(5, 0.005, [1.0, 0.0, 2.0], [1.0, 0.0, 0.0, 0.0]))
    assert ee.pos == (1.0, 0.0, 2.0)


@pytest.mark.parametrize(
    "payload, reason",
    [
        (b"\xc1garbage", "not valid msgpack"),
        (msgpack.packb({"force": [1, 2, 3]}), "lacks fields"),
        (msgpack.packb({"force": [1, 2], "torque": [0, 0, 0]}), "3 elements"),
        (msgpack.packb({"force": [1, "a", 3], "torque": [0, 0, 0]}), "must be a number"),
        (msgpack.packb({"force": [math.nan, 0, 0], "torque": [0, 0, 0]}), "finite"),
        (msgpack.packb({"force": [math.inf, 0, 0], "torque": [0, 0, 0]}), "finite"),
        (msgpack.packb({"force": [1000, 0, 0], "torque": [0, 0, 0]}), "beyond the bound"),
        (msgpack.packb({"force": [0, 0, 0], "torque": [0, 0, 0], "extra": 1}), "unknown fields"),
        (msgpack.packb([1, 2, 3]), "must be a map"),
        (msgpack.packb({"force": [0, 0, 0], "torque": [0, 0, 0], b"a": 1, "b": 2}), "not strings"),
    ],
)
def test_bad_wrench_is_refused(payload, reason):
    """Wrong type, length, NaN, infinity, out of bound or unknown fields: WireError with the reason."""
    with pytest.raises(WireError, match=reason):
        decode_wrench(payload, 500.0, 100.0)


def test_bad_gain_rows_are_refused():
    """A row of the wrong size, for another joint, negative diagonal or non-finite is refused."""
    good = msgpack.unpackb(encode_gains(ROW))
    for change, reason in [
        ({"stiffness_row": [1.0, 2.0]}, "3 elements"),
        ({"joint": 2}, "received by joint 1"),
        ({"stiffness_row": [1.0, -2.0, 0.0]}, "diagonal"),
        ({"damping_row": [0.0, math.nan, 0.0]}, "finite"),
        ({"dq_d": [0.0, 0.0]}, "3 elements"),
        ({"inertia_row": [0.0, 0.1]}, "3 elements"),
        ({"inertia_row": [0.0, -0.1, 0.0]}, "diagonal"),
        ({"inertia_row": [math.inf, 0.1, 0.0]}, "finite"),
        ({"decoupler": 1}, "true or false"),
        ({"v": 9}, "protocol version"),
        ({"v": True}, "protocol version"),
        ({"joint": True}, "received by joint 1"),
        ({"k_apply": -1}, "non-negative integer"),
    ]:
        with pytest.raises(WireError, match=reason):
            decode_gains(msgpack.packb({**good, **change}), 3, 1)


def test_bad_hot_path_messages_are_refused():
    """Sense/cmd/angle with a wrong version, length, step or value are refused."""
    with pytest.raises(WireError, match="protocol version"):
        decode_sense(msgpack.packb([1, 0, 0.0, 0.0, 0.0, 0.0]))  # version 1 is gone
    with pytest.raises(WireError, match="protocol version 4, expected"):
        decode_sense(msgpack.packb([4, 0, 0.0, 0.0, 0.0, 0.0]))  # version 4 had no brake
    with pytest.raises(WireError, match="array of 7"):
        decode_sense(msgpack.packb([PROTOCOL_VERSION, 0, 0.0]))
    with pytest.raises(WireError, match="brake must be true or false"):
        decode_sense(msgpack.packb([PROTOCOL_VERSION, 0, 0.0, 0.0, 0.0, 0.0, 1]))
    with pytest.raises(WireError, match="non-negative integer"):
        decode_angle(msgpack.packb([PROTOCOL_VERSION, 1.5, 0.0, 0.0, 0.0, 0.0]))
    with pytest.raises(WireError, match="array of 6"):
        decode_angle(msgpack.packb([PROTOCOL_VERSION, 1, 0.0, 0.0, 0.0]))
    with pytest.raises(WireError, match="ddq must be finite"):
        decode_angle(msgpack.packb([PROTOCOL_VERSION, 1, 0.0, 0.0, 0.0, math.inf]))
    with pytest.raises(WireError, match="beyond the bound"):
        decode_command(msgpack.packb([PROTOCOL_VERSION, 3, 0.003, 1e9]), 100.0)
    with pytest.raises(WireError, match="finite"):
        decode_command(msgpack.packb([PROTOCOL_VERSION, 3, 0.003, math.nan]), 100.0)


def test_set_request_validation():
    """Empty, unknown field or non-bool decoupler requests are refused."""
    assert decode_set_request(msgpack.packb({"decoupler": False})) == {"decoupler": False}
    for bad, reason in [
        ({}, "empty"),
        ({"stiff": [1]}, "unknown fields"),
        ({"decoupler": "no"}, "true or false"),
        ({"q0": [0.1, math.nan]}, "finite"),
    ]:
        with pytest.raises(WireError, match=reason):
            decode_set_request(msgpack.packb(bad))


def test_a_shutdown_signal_inside_a_decoder_is_not_taken_for_bad_input(monkeypatch):
    """SIGTERM landing inside msgpack must stop the process, not be logged as a rejected message."""
    from dicontrol.protocol import wire
    from dicontrol.runtime.lifecycle import Shutdown

    def interrupted(*args, **kwargs):
        raise Shutdown("SIGTERM")

    monkeypatch.setattr(wire.msgpack, "unpackb", interrupted)
    with pytest.raises(Shutdown):
        decode_angle(b"\x95\x01\x00\x00\x00\x00")


def test_contact_estimate_and_external_torque():
    """The contact, wrench-estimate and external-torque messages round-trip and refuse bad content."""
    from dicontrol.protocol.wire import (
        ContactState,
        ExternalTorque,
        WrenchEstimate,
        decode_contact,
        decode_external_torque,
        decode_wrench_estimate,
        encode_contact,
        encode_external_torque,
        encode_wrench_estimate,
    )

    c = ContactState(10, 0.01, (-3.9, 0.0, 0.1), (0.0, 0.02, 0.0), (0.0002, -0.3), 1)
    assert decode_contact(encode_contact(c), 2) == c
    with pytest.raises(WireError, match="penetration must have 1 elements"):
        decode_contact(encode_contact(c), 1)
    w = WrenchEstimate(10, 0.01, (1.0, 2.0, 3.0), (0.1, 0.2, 0.3))
    assert decode_wrench_estimate(encode_wrench_estimate(w)) == w
    with pytest.raises(WireError, match="force must be a list of 3 numbers"):
        decode_wrench_estimate(msgpack.packb({"k": 1, "t": 0.0, "force": 1.0, "torque": [0, 0, 0]}))
    e = ExternalTorque(20, 0.02, 0.3, -1.25)
    assert decode_external_torque(encode_external_torque(e)) == e
    with pytest.raises(WireError, match="tau must be finite"):
        decode_external_torque(msgpack.packb([PROTOCOL_VERSION, 1, 0.0, 0.0, math.inf]))


def test_set_request_pose():
    """A set request's pose decodes to three numbers; a pose of another length, or with q0 beside it, is refused."""
    assert decode_set_request(msgpack.packb({"pose": [0.5, 0, 0.3]}))["pose"] == (0.5, 0.0, 0.3)
    with pytest.raises(WireError, match="pose must be a list of 3 numbers"):
        decode_set_request(msgpack.packb({"pose": [0.5, 0.3]}))
    with pytest.raises(WireError, match="a pose or q0, not both"):
        decode_set_request(msgpack.packb({"pose": [0.5, 0, 0.3], "q0": [0, 0, 0]}))
