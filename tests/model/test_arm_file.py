"""An arm's settings file: read with a reason for every bad key, and served to hosts that have no copy."""

import shutil

import pytest
import yaml

from dicontrol.common.errors import ConfigError, ModelError
from dicontrol.model.arm_file import local_robot, read_arm_file, served_files, spec_from_dict
from dicontrol.model.mujoco_model import model_sha256
from dicontrol.model.robots import get_robot

OUTSIDE = '<asset><mesh file="/etc/hostname"/></asset><worldbody>'  # a model naming a file outside the copy
PLANAR2R = {
    "name": "mine",
    "model": "planar2r.xml",
    "ee_site": "ee",
    "task": ["x", "z"],
    "q0": [0.5, -1.3],
    "stiffness": [400.0, 250.0],
}


def settings(tmp_path, **change):
    """A settings file beside a copy of the catalogue's planar2r model."""
    shutil.copy(get_robot("planar2r").model_path, tmp_path / "planar2r.xml")
    path = tmp_path / "mine.yaml"
    path.write_text(yaml.safe_dump({**PLANAR2R, **change}))
    return path


def test_a_settings_file_is_an_arm_like_the_catalogues(tmp_path):
    """A settings file gives an arm like a catalogue entry, with the same model hash for the same model bytes."""
    spec = get_robot(str(settings(tmp_path)))
    assert spec.name == "mine" and spec.model_path == (tmp_path / "planar2r.xml").resolve()
    assert spec.task == ("x", "z") and spec.q0 == (0.5, -1.3) and spec.extra is None
    assert model_sha256(spec) == model_sha256(get_robot("planar2r"))  # the same bytes


@pytest.mark.parametrize(
    "change, message",
    [
        ({"q0": "0.5"}, "q0 must be a list of numbers"),
        ({"model": "other.xml"}, "its model file .*other.xml does not exist"),
        ({"colour": "red"}, r"unknown keys \['colour'\]"),
        ({"task": ["x"]}, "one entry per joint"),
        ({"extra": 3}, "extra must be a task coordinate's name"),
    ],
)
def test_a_bad_settings_file_is_refused_naming_the_key(tmp_path, change, message):
    """A settings file with a bad value or an unknown key is refused with a message naming the key."""
    with pytest.raises(ModelError, match=message):
        read_arm_file(str(settings(tmp_path, **change)))


def test_a_missing_key_and_a_missing_file_are_named(tmp_path):
    """A settings file missing a key is refused naming the key, and an absent file is refused naming the file."""
    with pytest.raises(ModelError, match="missing ee_site"):
        spec_from_dict({k: v for k, v in PLANAR2R.items() if k != "ee_site"}, tmp_path / "x.yaml")
    with pytest.raises(ConfigError, match="no arm settings file nowhere.yaml on this host"):
        get_robot("nowhere.yaml")


def test_a_host_without_the_files_gets_the_served_copy_and_the_same_hash(tmp_path, monkeypatch):
    """A host without the arm's files runs it from the served copy with the same hash; a host with them uses its own."""
    monkeypatch.setenv("DIC_MODEL_CACHE", str(tmp_path / "cache"))
    here = settings(tmp_path)
    copy = served_files(str(here))
    assert copy is not None and copy["model"]["name"] == "planar2r.xml"
    elsewhere = str(tmp_path / "other-host" / "mine.yaml")  # the path the orchestrator's host uses, absent here
    local = local_robot(elsewhere, copy, "agent0")
    assert local != elsewhere and get_robot(local).name == "mine"
    assert model_sha256(get_robot(local)) == model_sha256(get_robot(str(here)))
    assert local_robot(str(here), copy, "agent0") == str(here)  # a host with the file uses its own


def test_a_host_without_the_files_and_no_copy_is_told_what_to_copy(tmp_path):
    """A host without the arm's files and with no served copy is told which files to copy there."""
    with pytest.raises(ConfigError, match="copy /x/mine.yaml and its model file here"):
        local_robot("/x/mine.yaml", None, "plant")


# A couple of hundred bytes that safe_load would expand into 9**5 strings (an alias bomb; 9**9 from 401 bytes)
ALIAS_BOMB = "\n".join(
    ["a: &a [" + ",".join(["x"] * 9) + "]"]
    + [f"{chr(98 + i)}: &{chr(98 + i)} [" + ",".join([f"*{chr(97 + i)}"] * 9) + "]" for i in range(4)]
    + ["model: planar2r.xml"]
)


@pytest.mark.parametrize(
    "tamper, message",
    [
        (lambda c: c["settings"].update(name="../mine.yaml"), "names the files"),
        (lambda c: c["model"].update(name=""), "names the files"),
        (lambda c: c["model"].update(name="mine.yaml"), "names the files"),
        (lambda c: c["model"].update(text=b"<mujoco/>"), "must be text"),
        (lambda c: c.pop("model"), "not a map of settings and model"),
        (
            lambda c: c["settings"].update(text=c["settings"]["text"].replace("planar2r.xml", "/etc/some.xml")),
            "name the model '/etc/some.xml', not the file 'planar2r.xml'",
        ),
        (
            lambda c: c["model"].update(text=c["model"]["text"].replace("<worldbody>", OUTSIDE)),
            "its model names other files",
        ),
        (lambda c: c["settings"].update(text=ALIAS_BOMB), "an alias"),  # refused before it expands
        (lambda c: c["model"].update(text=c["model"]["text"] + " " * 1_000_000), "more than the 1,000,000"),
    ],
)
def test_a_tampered_copy_is_refused_with_the_reason(tmp_path, monkeypatch, tamper, message):
    """A served copy that is malformed, names files outside itself, holds an alias bomb or is bigger than a
    served copy may be is refused with the reason, in a message of a few hundred characters at most."""
    monkeypatch.setenv("DIC_MODEL_CACHE", str(tmp_path / "cache"))
    copy = served_files(str(settings(tmp_path)))
    tamper(copy)
    with pytest.raises(ConfigError, match=message) as refused:
        local_robot("/x/mine.yaml", copy, "plant")
    assert len(str(refused.value)) < 1000


def test_the_copy_keeps_the_bytes_and_the_hash_covers_the_settings(tmp_path, monkeypatch):
    """A model with CRLF line ends arrives byte for byte (the same hash); two hosts whose settings files differ
    (another task stiffness) have different hashes, so the one that differs refuses to join."""
    monkeypatch.setenv("DIC_MODEL_CACHE", str(tmp_path / "cache"))
    here = settings(tmp_path)
    model = tmp_path / "planar2r.xml"
    model.write_bytes(model.read_bytes().replace(b"\n", b"\r\n"))
    local = local_robot("/x/mine.yaml", served_files(str(here)), "plant")
    assert model_sha256(get_robot(local)) == model_sha256(get_robot(str(here)))
    other = tmp_path / "other"
    other.mkdir()
    assert model_sha256(get_robot(str(settings(other, stiffness=[400.0, 251.0])))) != model_sha256(get_robot(local))


def test_the_served_configuration_carries_the_copy_and_a_part_elsewhere_joins_with_it(tmp_path, monkeypatch):
    """What the orchestrator serves for a settings-file arm, checked as a part on another host checks it."""
    from dicontrol.protocol.wire import PROTOCOL_VERSION
    from dicontrol.runtime.lifecycle import check_served_config
    from orchestrator.resolve import resolve_config

    monkeypatch.setenv("DIC_MODEL_CACHE", str(tmp_path / "cache"))
    here = settings(tmp_path)
    cfg = resolve_config(str(here))
    served = {
        **cfg.to_dict(),
        "protocol": PROTOCOL_VERSION,
        "model_sha256": model_sha256(get_robot(str(here))),
        "arm_files": served_files(str(here)),
    }
    served["robot"] = str(tmp_path / "not-here" / "mine.yaml")
    joined = check_served_config(served, "agent0")
    assert get_robot(joined.robot).name == "mine" and joined.stiffness == cfg.stiffness
    served["model_sha256"] = "0" * 64
    with pytest.raises(ConfigError, match="every host must have the same model file"):
        check_served_config(served, "agent0")
