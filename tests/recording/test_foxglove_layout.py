"""The Foxglove layout in the repository is the one dicontrol.recording.layout builds with the SDK's layout
types, and every topic it shows is one the recorder writes."""

import json
import re
from pathlib import Path

import foxglove

from dicontrol.bus.memory_bus import MemoryNetwork
from dicontrol.recording.layout import layout_json
from dicontrol.recording.recorder import Recorder
from orchestrator.resolve import resolve_config

LAYOUT = Path(__file__).resolve().parents[2] / "docs" / "foxglove-layout.json"


def _topics(node, out):
    if isinstance(node, dict):
        for key, value in node.items():
            if key == "topics" and isinstance(value, dict):
                out.update(value)
            _topics(value, out)
    elif isinstance(node, list):
        for value in node:
            _topics(value, out)
    elif isinstance(node, str) and (m := re.match(r"(/[a-z_]+)[.\[]", node)):
        out.add(m.group(1))
    elif isinstance(node, str) and re.fullmatch(r"/[a-z_]+", node):
        out.add(node)
    return out


def test_the_committed_layout_is_the_generated_one():
    """The committed Foxglove layout is, byte for byte, the one the layout module generates."""
    assert LAYOUT.read_text() == layout_json(), "regenerate: python -m dicontrol.recording.layout > " + str(LAYOUT)


def test_every_topic_of_the_layout_is_recorded(tmp_path):
    """Every topic the layout shows is one the recorder writes, the scene, joints, contact, estimate and log too."""
    cfg = resolve_config("planar3r", environment=("wall:normal=-x,offset=1.2",))
    context = foxglove.Context()
    writer = foxglove.open_mcap(str(tmp_path / "r.mcap"), context=context)
    recorder = Recorder(MemoryNetwork().bus("recorder"), cfg, context)
    recorded = {
        ch.topic()
        for ch in [
            recorder.ch_joints,
            recorder.ch_pose,
            recorder.ch_tf,
            recorder.ch_scene,
            recorder.ch_log,
            *recorder.ch_json.values(),
        ]
    }
    recorder.close()
    writer.close()
    shown = _topics(json.loads(LAYOUT.read_text()), set())
    assert shown and shown <= recorded, shown - recorded
    assert {"/scene", "/joint_states", "/contact", "/wrench_estimate", "/log"} <= shown
