"""A part joins only an orchestrator of its own protocol version and model file (parts on separate hosts)."""

import pytest

from dicontrol.common.errors import ConfigError
from dicontrol.model.mujoco_model import model_sha256
from dicontrol.model.robots import get_robot
from dicontrol.protocol.wire import PROTOCOL_VERSION, decode_map
from dicontrol.runtime.lifecycle import check_served_config
from orchestrator.resolve import resolve_config


def _served(**change):
    cfg = resolve_config("planar3r")
    return {
        **cfg.to_dict(),
        "protocol": PROTOCOL_VERSION,
        "model_sha256": model_sha256(get_robot("planar3r")),
        **change,
    }


def test_the_served_configuration_of_the_same_version_and_model_is_taken():
    """A served configuration of this protocol version and model is taken as the orchestrator resolved it."""
    assert check_served_config(_served(), "agent0") == resolve_config("planar3r")


def test_the_orchestrator_serves_its_version_and_model_hash():
    """The orchestrator serves its protocol version and its model file's SHA-256 with its configuration."""
    from dicontrol.bus.memory_bus import MemoryNetwork
    from dicontrol.protocol.keys import Keys
    from orchestrator.orchestrator_part import Orchestrator

    net = MemoryNetwork()
    Orchestrator(net.bus("orchestrator"), resolve_config("planar3r"))
    served = decode_map(net.bus("x").query(Keys("arm").config)[0].payload, "config")
    assert served["protocol"] == PROTOCOL_VERSION
    assert served["model_sha256"] == model_sha256(get_robot("planar3r")) and len(served["model_sha256"]) == 64


@pytest.mark.parametrize(
    "change, reason",
    [
        ({"protocol": 4}, f"protocol version 4, this agent0 version {PROTOCOL_VERSION}"),
        ({"protocol": None}, "protocol version None"),
        ({"model_sha256": "ab" * 32}, "has SHA-256 'abab"),
    ],
)
def test_another_version_or_model_is_refused_naming_both(change, reason):
    """Another protocol version or model hash is refused, naming the served one and this part's own."""
    with pytest.raises(ConfigError, match=reason) as exc:
        check_served_config(_served(**change), "agent0")
    if "model_sha256" in change:
        ours = model_sha256(get_robot("planar3r"))
        assert ours in str(exc.value) and "planar3r.xml" in str(exc.value)


def test_the_hash_is_of_the_file_and_of_what_it_includes(tmp_path):
    """The model hash is of the file's bytes, wherever it lies, and changes when the file or a file it includes does."""
    import dataclasses

    spec = get_robot("planar3r")
    copy = tmp_path / "planar3r.xml"
    copy.write_bytes(spec.model_path.read_bytes())
    same = dataclasses.replace(spec, model_path=copy)
    assert model_sha256(same) == model_sha256(spec)  # the bytes, not where the file is
    copy.write_bytes(spec.model_path.read_bytes() + b"<!-- edited -->")
    assert model_sha256(same) != model_sha256(spec)
    # A model split in two: editing the included file changes the hash of the file that includes it.
    (tmp_path / "body.xml").write_text("<mujoco><worldbody><body name='b'/></worldbody></mujoco>")
    main = tmp_path / "main.xml"
    main.write_text("<mujoco><include file='body.xml'/></mujoco>")
    split = dataclasses.replace(spec, model_path=main)
    before = model_sha256(split)
    (tmp_path / "body.xml").write_text("<mujoco><worldbody><body name='c'/></worldbody></mujoco>")
    assert model_sha256(split) != before
