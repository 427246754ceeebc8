"""The ROS 2 bridge's inputs are bounded and ordered: a full inbox refuses (and counts) what comes next; a sample
must come after its publisher's last one and near this host's clock; the publishers remembered are bounded."""

import queue
import time
from types import SimpleNamespace

import pytest

from dicontrol.ros2 import bridge as bridge_module
from dicontrol.ros2.bridge import INBOX_MAX, Ros2Bridge
from dicontrol.runtime.rejections import Rejections


def _bridge():
    """A bridge's input side alone (no Zenoh session): its inbox, its ROS input keys, its counters."""
    b = object.__new__(Ros2Bridge)
    b.inbox = queue.Queue(maxsize=INBOX_MAX)
    b.in_keys = {"wrench": "0/wrench/geometry_msgs::msg::dds_::WrenchStamped_/x"}
    b.rejections = Rejections("ros2-bridge")
    b.last_sequence = bridge_module.collections.OrderedDict()
    return b


def _sample(payload=b"x", attachment=None):
    return SimpleNamespace(payload=SimpleNamespace(to_bytes=lambda: payload), attachment=attachment)


def test_a_full_inbox_refuses_and_counts_what_comes_next():
    """INBOX_MAX samples wait; the next is refused with the reason and counted, never queued."""
    b = _bridge()
    for _ in range(INBOX_MAX + 3):
        b._on_ros("wrench", _sample())
    assert b.inbox.qsize() == INBOX_MAX
    key = b.in_keys["wrench"]
    assert b.rejections.counts[key] == 3 and "inbox is full" in b.rejections.last_reason[key]


def test_a_sample_must_follow_its_publishers_last_and_be_recent(monkeypatch):
    """Sequence numbers per publisher (GID) grow, another publisher has its own; a sample far from this host's clock
    either way is refused; only PUBLISHERS_KEPT publishers are remembered, the oldest forgotten first."""
    b, now = _bridge(), time.time_ns()
    one, two = bytes(16), bytes(range(16))
    b._check_order_and_age("wrench", 1, now, one)
    b._check_order_and_age("wrench", 1, now, two)  # another publisher
    for seq in (1, 0):
        with pytest.raises(ValueError, match=f"sequence number {seq} is not after this publisher's 1"):
            b._check_order_and_age("wrench", seq, now, one)
    b._check_order_and_age("wrench", 5, now, one)
    with pytest.raises(ValueError, match="10.0 s behind this host's clock"):
        b._check_order_and_age("wrench", 6, now - 10 * 10**9, one)
    with pytest.raises(ValueError, match="ahead of this host's clock"):
        b._check_order_and_age("wrench", 7, now + 10 * 10**9, one)
    monkeypatch.setattr(bridge_module, "PUBLISHERS_KEPT", 2)
    b._check_order_and_age("wrench", 1, now, b"\x02" * 16)
    assert len(b.last_sequence) == 2 and ("wrench", two) not in b.last_sequence  # the oldest forgotten
