"""zenoh-cli's `dic` codec, loaded the way zenoh-cli loads plug-ins (its entry-point groups)."""

import json

import pytest

from dicontrol.protocol import wire

zenoh_cli = pytest.importorskip("zenoh_cli", reason="zenoh-cli is in the dev extra (pip install -e '.[dev]')")


@pytest.fixture(scope="module")
def codecs():
    encoders, decoders = zenoh_cli.gather_plugins()
    assert "dic" in encoders and "dic" in decoders, "the entry points of pyproject.toml are not installed"
    zenoh_cli.load_plugins(encoders, decoders)
    return zenoh_cli.ENCODERS["dic"], zenoh_cli.DECODERS["dic"]


def test_the_decoder_prints_one_line_of_json(codecs):
    """The decoder prints a message as one line of JSON with its key, kind, joint and fields."""
    _, decode = codecs
    line = decode("dic/arm/joint/2/sense", wire.encode_sense(wire.Sense(3, 0.003, 0.5, 0.0, 1.5, True)))
    assert "\n" not in line
    assert json.loads(line) == {
        "key": "dic/arm/joint/2/sense",
        "kind": "sense",
        "joint": 2,
        "message": {"k": 3, "t": 0.003, "q": 0.5, "dq": 0.0, "tau": 1.5, "brake": True},
    }


def test_the_encoder_writes_what_the_parts_accept_and_refuses_the_rest(codecs):
    """The encoder writes wrenches and set requests as the parts decode them, and refuses anything else naming why."""
    encode, _ = codecs
    payload = encode("dic/arm/plant/wrench", '{"force": [1, 0, 0], "torque": [0, 0, 0.5]}')
    assert wire.decode_wrench(payload, 100.0, 10.0) == wire.Wrench((1.0, 0.0, 0.0), (0.0, 0.0, 0.5))
    assert wire.decode_set_request(encode("dic/arm/orchestrator/set", '{"decoupler": false}')) == {"decoupler": False}
    for key, value, reason in [
        ("dic/arm/plant/wrench", '{"force": [1, 0]}', "lacks fields"),
        ("dic/arm/plant/wrench", "[1, 2]", "is a JSON object"),
        ("dic/arm/orchestrator/set", '{"stiffness": "soft"}', "stiffness must be a list"),
        ("dic/arm/joint/0/cmd", "{}", "writes dic/<arm>/plant/wrench or orchestrator/set"),
        ("dic/arm/plant/wrench", "{force", "not JSON"),
    ]:
        with pytest.raises(ValueError, match=reason):
            encode(key, value)
