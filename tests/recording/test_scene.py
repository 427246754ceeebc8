"""The arm for a 3-D view: chained frames are MuJoCo's kinematics, geoms become primitives, the wrench an
arrow; and the recorder writes them (memory bus, an MCAP file read back)."""

import json

import mujoco
import numpy as np
import pytest

from dicontrol.model.mujoco_model import load_mujoco_model
from dicontrol.model.robots import get_robot
from dicontrol.recording.scene import ARROW_M_PER_N, ARROW_MAX_M, ArmScene, wrench_arrow


def chain(transforms, child):
    """World position and rotation matrix of ``child`` from parent -> child transforms."""
    by_child = {t.child: t for t in transforms}
    pos, R = np.zeros(3), np.eye(3)
    while child != "world":
        t = by_child[child]
        R_t = np.zeros(9)
        mujoco.mju_quat2Mat(R_t, np.array(t.rotation))
        R_t = R_t.reshape(3, 3)
        pos, R = R_t @ pos + np.array(t.translation), R_t @ R
        child = t.parent
    return pos, R


@pytest.mark.parametrize("robot", ["planar3r", "grla", "panda"])
def test_chained_frames_are_mujocos_forward_kinematics(robot):
    """Chaining the scene's frames gives MuJoCo's body and end-effector poses at any posture."""
    spec = get_robot(robot)
    model = load_mujoco_model(spec)
    scene, data = ArmScene(model, spec.ee_site), mujoco.MjData(model)
    rng = np.random.default_rng(5)
    for q in rng.uniform(-2, 2, size=(5, spec.joints)):
        transforms = scene.transforms(q)
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        for b in range(1, model.nbody):
            pos, R = chain(transforms, model.body(b).name)
            np.testing.assert_allclose(pos, data.xpos[b], atol=1e-12)
            np.testing.assert_allclose(R, data.xmat[b].reshape(3, 3), atol=1e-12)
        pos, _ = chain(transforms, "ee")
        np.testing.assert_allclose(pos, data.site_xpos[model.site(spec.ee_site).id], atol=1e-12)
        assert np.allclose(scene.equilibrium(q).translation, pos, atol=1e-12)


def test_a_capsule_is_a_cylinder_and_two_spheres():
    """A capsule is drawn as a cylinder between two spheres, and a box as a cube of its full size."""
    model = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><body name="b"><joint/><geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03"/>'
        '<geom type="box" size="0.1 0.2 0.3" pos="1 0 0"/><site name="ee"/></body></worldbody></mujoco>'
    )
    shapes = ArmScene(model, "ee").primitives()["b"]
    cylinder = next(p for p in shapes if p.kind == "cylinder")
    assert cylinder.size == pytest.approx((0.06, 0.06, 0.4)) and cylinder.position == pytest.approx((0.2, 0, 0))
    ends = sorted(p.position[0] for p in shapes if p.kind == "sphere")
    assert ends == pytest.approx([0.0, 0.4])
    box = next(p for p in shapes if p.kind == "cube")
    assert box.size == pytest.approx((0.2, 0.4, 0.6)) and box.position == pytest.approx((1, 0, 0))


@pytest.mark.parametrize("force", [(3.0, 0, 0), (-3.0, 0, 0), (0, 0, -5.0), (1.0, 2.0, -2.0), (0, 0.001, 0)])
def test_the_wrench_arrow_points_along_the_force(force):
    """The wrench arrow points along the force with a length that grows with it up to a cap; no force, no arrow."""
    rotation, length = wrench_arrow(np.array(force))
    x = np.zeros(3)
    mujoco.mju_rotVecQuat(x, np.array([1.0, 0, 0]), np.array(rotation))
    np.testing.assert_allclose(x, np.array(force) / np.linalg.norm(force), atol=1e-12)
    assert length == pytest.approx(min(ARROW_MAX_M, ARROW_M_PER_N * np.linalg.norm(force)))
    assert wrench_arrow(np.zeros(3)) is None


def test_the_recorder_writes_the_frames_the_geometry_the_arrow_and_the_equilibrium(tmp_path):
    """The recorder writes the body frames, the wrench arrow at the tip and the equilibrium frame of the gain row."""
    import foxglove
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from dicontrol.bus.memory_bus import MemoryNetwork
    from dicontrol.protocol import wire
    from dicontrol.protocol.keys import Keys
    from dicontrol.recording.recorder import Recorder
    from orchestrator.resolve import resolve_config

    cfg = resolve_config("planar3r")
    net = MemoryNetwork()
    bus, sender = net.bus("recorder"), net.bus("plant")
    context = foxglove.Context()
    writer = foxglove.open_mcap(str(tmp_path / "r.mcap"), context=context)
    recorder = Recorder(bus, cfg, context)
    keys = Keys(cfg.arm)
    q = [0.4, -1.0, 0.5]
    sender.publisher(keys.plant_state).put(wire.encode_state(5, 0.005, q, [0.0] * 3, [0.0, 0.0, -4.0, 0, 0, 0]))
    q_d = [0.3, -0.9, 0.4]
    row = wire.GainRow(
        version=7,
        k_apply=50,
        t_apply=0.05,
        joint=0,
        stiffness_row=(1.0, 0.0, 0.0),
        damping_row=(1.0, 0.0, 0.0),
        q_d=tuple(q_d),
        decoupler=True,
        dq_d=(0.0,) * 3,
    )
    sender.publisher(keys.gains(0)).put(wire.encode_gains(row))
    net.pump()
    recorder.close()
    writer.close()
    with (tmp_path / "r.mcap").open("rb") as f:
        got = [
            (c.topic, d)
            for _, c, _, d in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/scene", "/tf"]
            )
        ]
    scene = ArmScene(load_mujoco_model(get_robot("planar3r")), "ee")
    ee, _ = scene.ee_pose(q)
    (update,) = [d for t, d in got if t == "/scene"]
    arrow = next(e for e in update.entities if e.id == "wrench").arrows[0]
    assert [arrow.pose.position.x, arrow.pose.position.y, arrow.pose.position.z] == pytest.approx(list(ee))
    assert arrow.shaft_length + arrow.head_length == pytest.approx(4.0 * ARROW_M_PER_N)
    assert {e.frame_id for e in update.entities if e.id.startswith("body:")} == {"link1", "link2", "link3"}
    equilibrium = [f for t, d in got if t == "/tf" for f in d.transforms if f.child_frame_id == "equilibrium"]
    assert len(equilibrium) == 1
    e = equilibrium[0].translation
    assert [e.x, e.y, e.z] == pytest.approx(list(scene.ee_pose(q_d)[0]), abs=1e-12)


def test_surfaces_contact_and_estimate_are_recorded(tmp_path):
    """An arm with a wall: the wall is drawn in the world frame at its size, the tip sphere on the end
    effector's body; the surface's push is an arrow, and /contact and /wrench_estimate hold the messages."""
    import foxglove
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    from dicontrol.bus.memory_bus import MemoryNetwork
    from dicontrol.protocol import wire
    from dicontrol.protocol.keys import Keys
    from dicontrol.recording.recorder import Recorder
    from orchestrator.resolve import resolve_config

    cfg = resolve_config("planar3r", environment=("wall:normal=-x,offset=1.2,stiffness=5000",))
    net = MemoryNetwork()
    bus, sender = net.bus("recorder"), net.bus("plant")
    context = foxglove.Context()
    writer = foxglove.open_mcap(str(tmp_path / "r.mcap"), context=context)
    recorder = Recorder(bus, cfg, context)
    keys = Keys(cfg.arm)
    q = [0.4, -1.0, 0.5]
    sender.publisher(keys.plant_state).put(wire.encode_state(5, 0.005, q, [0.0] * 3, [0.0] * 6))
    sender.publisher(keys.plant_contact).put(
        wire.encode_contact(wire.ContactState(5, 0.005, (-3.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0006,), 1))
    )
    sender.publisher(keys.wrench_estimate).put(
        wire.encode_wrench_estimate(wire.WrenchEstimate(10, 0.01, (-2.9, 0.0, 0.1), (0.0, 0.0, 0.0)))
    )
    sender.publisher(keys.wrench_estimate).put(b"\x01not an estimate")
    net.pump()
    recorder.close()
    writer.close()
    with (tmp_path / "r.mcap").open("rb") as f:
        got = [
            (c.topic, d)
            for _, c, _, d in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/scene"]
            )
        ]
    with (tmp_path / "r.mcap").open("rb") as f:
        raw = [
            (c.topic, json.loads(m.data))
            for _, c, m in make_reader(f).iter_messages(topics=["/contact", "/wrench_estimate"])
        ]
    entities = [e for _, d in got for e in d.entities]
    world = next(e for e in entities if e.id == "body:world")
    assert any(c.size.x == pytest.approx(0.2) and c.size.y == pytest.approx(4.0) for c in world.cubes)
    contact = next(e for e in entities if e.id == "contact")
    assert contact.arrows and contact.arrows[0].shaft_length + contact.arrows[0].head_length == pytest.approx(
        3.0 * ARROW_M_PER_N
    )
    assert [t for t, _ in raw] == ["/contact", "/wrench_estimate"]
    assert raw[1][1]["force"] == [-2.9, 0.0, 0.1]
    assert recorder.rejections.snapshot()["rejected"] == {keys.wrench_estimate: 1}
