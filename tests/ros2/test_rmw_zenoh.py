"""rmw_zenoh's names, attachment and tokens, and the bridge's messages (decoded by rosbags, not by us)."""

import math
import struct

import pytest

from dicontrol.recording.scene import Transform
from dicontrol.ros2 import messages as ros
from dicontrol.ros2.rmw_zenoh import (
    Node,
    attachment,
    dds_type,
    fully_qualified,
    parse_attachment,
    qos_string,
    topic_key,
)

STRING_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"  # std_msgs/String


def test_keys_types_and_qos_as_rmw_zenoh_writes_them():
    """Topic keys, type names, QoS strings and liveliness tokens are written as rmw_zenoh writes them."""
    assert dds_type("std_msgs/msg/String") == "std_msgs::msg::dds_::String_"
    assert (
        topic_key(0, "/chatter", "std_msgs/msg/String", STRING_HASH)
        == f"0/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}"
    )
    assert ros.type_hash("std_msgs/msg/String") == STRING_HASH  # rosbags' hash is the distribution's
    assert fully_qualified("/", "joint_states") == "/joint_states"
    assert fully_qualified("/robot1", "joint_states") == "/robot1/joint_states"
    assert fully_qualified("robot1", "/tf") == "/tf"
    assert qos_string(depth=10) == "::,10:,:,:,,"
    assert qos_string(depth=1, transient_local=True) == ":1:,1:,:,:,,"
    node = Node(0, "ab" * 16, 0, "/", "talker")
    assert node.token() == f"@ros2_lv/0/{'ab' * 16}/0/0/NN/%/%/talker"
    assert (
        node.entity_token(10, "MP", "/chatter", "std_msgs/msg/String", STRING_HASH, qos_string(10))
        == f"@ros2_lv/0/{'ab' * 16}/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/{STRING_HASH}/::,10:,:,:,,"
    )
    with pytest.raises(ValueError, match="not a RIHS01"):
        topic_key(0, "/x", "std_msgs/msg/String", "abc")


def test_the_attachment_is_zenohs_serialization_of_two_int64_and_the_gid():
    """The attachment is Zenoh's serialization of sequence, time and GID; a missing or wrong-sized one is refused."""
    import zenoh

    gid = bytes(range(16))
    data = attachment(5, 1000, gid)
    assert data == bytes.fromhex("0500000000000000e80300000000000010") + gid
    assert data == zenoh.ext.z_serialize((zenoh.ext.Int64(5), zenoh.ext.Int64(1000), gid)).to_bytes()
    assert parse_attachment(data) == (5, 1000, gid)
    for bad, reason in [
        (None, "no attachment"),
        (data[:-1], "is 33 bytes"),
        (struct.pack("<qqB", 1, 2, 8) + gid[:8], "is 33 bytes"),
    ]:
        with pytest.raises(ValueError, match=reason):
            parse_attachment(bad)


def test_outgoing_messages_decode_with_rosbags():
    """The joint states, transforms and poses the bridge sends decode with rosbags to the values put in."""
    ts = ros.typestore()
    js = ts.deserialize_cdr(ros.joint_state(1.25, ["a", "b"], [0.1, 0.2], [0.0, -1.0], []), ros.JOINT_STATE)
    assert list(js.name) == ["a", "b"] and list(js.position) == [0.1, 0.2] and list(js.velocity) == [0.0, -1.0]
    assert (js.header.stamp.sec, js.header.stamp.nanosec) == (1, 250_000_000)
    tf = ts.deserialize_cdr(
        ros.tf_message(0.5, [Transform("world", "link1", (0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0))]), ros.TF_MESSAGE
    )
    (t,) = tf.transforms
    assert (t.header.frame_id, t.child_frame_id, t.transform.translation.z, t.transform.rotation.w) == (
        "world",
        "link1",
        1.0,
        1.0,
    )
    pose = ts.deserialize_cdr(ros.pose_stamped(0.5, "world", (0.1, 0.2, 0.3), (0.0, 1.0, 0.0, 0.0)), ros.POSE_STAMPED)
    assert (pose.pose.position.y, pose.pose.orientation.x, pose.pose.orientation.w) == (0.2, 1.0, 0.0)


@pytest.mark.parametrize(
    "frame, force, reason",
    [
        ("tool0", (1.0, 0, 0), "is in frame 'tool0'"),
        ("world", (math.inf, 0, 0), "not finite"),
        ("world", (600.0, 0, 0), "beyond the bounds 500 N"),
    ],
)
def test_an_incoming_wrench_is_refused_with_the_reason(frame, force, reason):
    """An incoming wrench in another frame, not finite, beyond the bounds or not CDR is refused with the reason."""
    with pytest.raises(ValueError, match=reason):
        ros.parse_wrench(ros.wrench_stamped(0.0, frame, force, (0, 0, 0)), 500.0, 100.0)
    assert ros.parse_wrench(ros.wrench_stamped(0.0, "", (1, 2, 3), (0, 0, 1)), 500.0, 100.0) == (
        (1.0, 2.0, 3.0),
        (0.0, 0.0, 1.0),
    )
    with pytest.raises(ValueError, match="not a CDR geometry_msgs/msg/WrenchStamped"):
        ros.parse_wrench(b"\x00\x01\x00\x00\x01", 500.0, 100.0)
