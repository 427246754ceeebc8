"""rmw_zenoh's conventions (ROS 2's Zenoh middleware, Jazzy 0.2.4 and later, Kilted, Rolling), as pure
functions: the key a topic's samples travel on, the attachment every sample carries, and the liveliness
tokens by which `ros2 node list` and `ros2 topic list` find a node and its publishers and subscriptions.

- Data key: ``<domain>/<topic without its slashes at the ends>/<pkg>::msg::dds_::<Name>_/RIHS01_<hash>``; a
  subscriber listens on exactly that key, so the type hash must be the ROS distribution's.
- Attachment: the sequence number (int64, from 1, one more per sample), the source timestamp (int64, ns since
  the Unix epoch), the publisher's GID (a LEB128 length, 16, then 16 bytes), little-endian: zenoh's own
  serialization of (int64, int64, bytes). Jazzy before 0.2.4 labelled each field; not spoken here.
- Liveliness: ``@ros2_lv/<domain>/<zid>/<node id>/<node id>/NN/<enclave>/<namespace>/<node>`` for a node and
  ``@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<MP|MS>/<enclave>/<namespace>/<node>/<topic>/<type>/<hash>/<qos>``
  for a publisher or subscription, every field with '/' written '%' (an empty one is '%').
- QoS: ``reliability:durability:history,depth:deadline:lifespan:liveliness``, a field left empty where it
  is rmw_zenoh's default (reliable, volatile, keep-last, depth 42, infinite durations, automatic).
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass

from dicontrol.protocol.ros2_topics import dds_type

GID_BYTES = 16
ATTACHMENT_BYTES = 8 + 8 + 1 + GID_BYTES
PUBLISHER, SUBSCRIPTION, NODE = "MP", "MS", "NN"


def fully_qualified(namespace: str, topic: str) -> str:
    """The topic's full name, ``/ns/topic`` (a topic starting with '/' is absolute already)."""
    if topic.startswith("/"):
        return topic
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    return f"{ns}/{topic}"


def topic_key(domain: int, topic: str, ros_type: str, type_hash: str) -> str:
    """The data key of a topic, e.g. ``0/joint_states/sensor_msgs::msg::dds_::JointState_/RIHS01_a13e...``."""
    if not 0 <= domain <= 232:
        raise ValueError(f"domain {domain} is not a ROS domain id (0..232)")
    if not type_hash.startswith("RIHS01_") or len(type_hash) != 7 + 64:
        raise ValueError(f"{type_hash!r} is not a RIHS01 type hash")
    return f"{domain}/{topic.strip('/')}/{dds_type(ros_type)}/{type_hash}"


def mangle(name: str) -> str:
    """A liveliness token field: '/' written '%', an empty name '%'."""
    return name.replace("/", "%") if name else "%"


def qos_string(depth: int = 10, reliable: bool = True, transient_local: bool = False) -> str:
    """rmw_zenoh's QoS field of a keep-last ``depth`` endpoint (defaults left empty)."""
    reliability = "" if reliable else "2"
    durability = "1" if transient_local else ""
    history = f",{depth}" if depth != 42 else ","
    return f"{reliability}:{durability}:{history}:,:,:,,"


@dataclass(frozen=True)
class Node:
    """A ROS node as rmw_zenoh names it: domain, the Zenoh session's id (hex), its id, namespace and name."""

    domain: int
    zid: str
    node_id: int
    namespace: str
    name: str
    enclave: str = "/"

    def token(self) -> str:
        """The node's liveliness token key."""
        return (
            f"@ros2_lv/{self.domain}/{self.zid}/{self.node_id}/{self.node_id}/{NODE}/{mangle(self.enclave)}/"
            f"{mangle(self.namespace)}/{mangle(self.name)}"
        )

    def entity_token(self, entity_id: int, kind: str, topic: str, ros_type: str, type_hash: str, qos: str) -> str:
        """A publisher's (MP) or subscription's (MS) liveliness token key on ``topic`` (its full name)."""
        if kind not in (PUBLISHER, SUBSCRIPTION):
            raise ValueError(f"entity kind {kind!r}: MP or MS")
        return (
            f"@ros2_lv/{self.domain}/{self.zid}/{self.node_id}/{entity_id}/{kind}/{mangle(self.enclave)}/"
            f"{mangle(self.namespace)}/{mangle(self.name)}/{mangle(topic)}/{dds_type(ros_type)}/{type_hash}/"
            f"{qos}"
        )


def gid_of(token: str) -> bytes:
    """A stable 16-byte GID for the endpoint of ``token`` (rmw_zenoh hashes the same key with XXH3-128;
    receivers only compare GIDs, to tell publishers apart and count lost samples)."""
    return hashlib.sha256(token.encode()).digest()[:GID_BYTES]


def attachment(sequence: int, timestamp_ns: int, gid: bytes) -> bytes:
    """The attachment of one sample: sequence number, source time [ns since the Unix epoch], GID."""
    if len(gid) != GID_BYTES:
        raise ValueError(f"a GID is {GID_BYTES} bytes, not {len(gid)}")
    return struct.pack("<qqB", sequence, timestamp_ns, GID_BYTES) + gid


def parse_attachment(data: bytes | None) -> tuple[int, int, bytes]:
    """(sequence, timestamp [ns], GID) of a sample's attachment; ValueError with the reason if it is not one."""
    if data is None:
        raise ValueError("no attachment (rmw_zenoh drops such samples)")
    if len(data) != ATTACHMENT_BYTES or data[16] != GID_BYTES:
        raise ValueError(
            f"an rmw_zenoh attachment is {ATTACHMENT_BYTES} bytes (int64, int64, 16-byte GID), got {len(data)}"
        )
    sequence, timestamp = struct.unpack_from("<qq", data)
    return sequence, timestamp, bytes(data[17:])
