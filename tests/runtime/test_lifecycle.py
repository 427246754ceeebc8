"""A part joins one arm: a second orchestrator or plant is refused at its start, and a part refuses to join an arm
that two orchestrators answer for."""

import pytest

from dicontrol.bus.interface import Message
from dicontrol.bus.memory_bus import MemoryNetwork
from dicontrol.common.errors import ConfigError
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.wire import encode_map
from dicontrol.runtime.lifecycle import fetch_config, refuse_a_second


def test_a_role_whose_token_is_up_is_refused_and_one_whose_token_vanished_is_not():
    """refuse_a_second: ConfigError naming the arm and the token while the orchestrator's token is up; nothing once
    it is gone (a restart after a death); another arm's token does not count."""
    net, keys = MemoryNetwork(), Keys("left")
    token = net.bus("first").declare_token(keys.alive("orchestrator"))
    net.bus("other-arm").declare_token(Keys("right").alive("plant"))
    with pytest.raises(ConfigError, match="arm 'left' already has one"):
        refuse_a_second(net.bus("second"), keys, "orchestrator")
    refuse_a_second(net.bus("plant"), keys, "plant")  # the right arm's plant is not this arm's
    token.undeclare()
    refuse_a_second(net.bus("second"), keys, "orchestrator")


def test_a_part_refuses_to_join_an_arm_that_two_orchestrators_answer_for():
    """Two answers to the configuration query (the memory bus keeps one queryable per key, so a bus that answers
    twice stands in for Zenoh's two orchestrators): fetch_config refuses, naming how many answered, instead of
    taking whichever came first."""
    keys = Keys("arm")

    class TwoOrchestrators:
        def query(self, key_expr, payload=None, timeout_s=1.0):
            return [Message(key_expr, encode_map({"v": 0})) for _ in range(2)]

    with pytest.raises(ConfigError, match="2 orchestrators answer on dic/arm/config"):
        fetch_config(TwoOrchestrators(), keys, 1.0, "plant")
