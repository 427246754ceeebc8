"""The in-memory bus: key expressions, ordered delivery on pump, queries, liveliness, stamps."""

import pytest

from dicontrol.bus.key_match import key_matches
from dicontrol.bus.memory_bus import InProcessStall, MemoryNetwork


@pytest.mark.parametrize(
    "expr, key, expected",
    [
        ("dic/arm/joint/*/cmd", "dic/arm/joint/3/cmd", True),
        ("dic/arm/joint/*/cmd", "dic/arm/joint/3/sense", False),
        ("dic/arm/stats/**", "dic/arm/stats/plant", True),
        ("dic/arm/stats/**", "dic/arm/stats/plant/final", True),
        ("dic/arm/stats/*", "dic/arm/stats/plant/final", False),
        ("dic/arm/**", "dic/other/x", False),
    ],
)
def test_key_expressions_match_like_zenoh(expr, key, expected):
    """`*` is one chunk, `**` any number of chunks."""
    assert key_matches(expr, key) is expected


def test_messages_wait_for_pump_and_arrive_in_order_with_their_stamps():
    """Nothing is delivered on publish; pump delivers in publication order; passed() is the largest stamp."""
    net = MemoryNetwork()
    a, b = net.bus("a"), net.bus("b")
    got = []
    b.subscribe("k/*", lambda m: got.append((m.key, m.payload, m.stamp)))
    pub = a.publisher("k/1")
    pub.put(b"x", stamp=3)
    pub.put(b"y", stamp=4)
    assert got == [] and b.passed("k/1") is None
    assert net.pump() == 2
    assert got == [("k/1", b"x", 3), ("k/1", b"y", 4)]
    assert b.passed("k/1") == 4


def test_queries_tokens_and_stalls():
    """Queryables answer synchronously, tokens are seen alive, a wait with nothing queued raises."""
    net = MemoryNetwork()
    a, b = net.bus("a"), net.bus("b")
    a.serve("q/one", lambda key, payload: [(key, payload + b"!")])
    assert [m.payload for m in b.query("q/one", b"hi")] == [b"hi!"]
    tok = a.declare_token("alive/a")
    assert b.alive("alive/*") == {"alive/a"}
    tok.undeclare()
    assert b.alive("alive/*") == set()
    with pytest.raises(InProcessStall):
        b.wait(0.1)


def test_watch_alive_reports_tokens_there_appearing_and_vanishing_on_the_watchers_poll():
    """A watch reports matching tokens appearing and vanishing, once each, on its bus's poll only, until undeclared."""
    net = MemoryNetwork()
    a, b = net.bus("a"), net.bus("b")
    first = a.declare_token("dic/arm/alive/agent0")
    seen = []
    watch = b.watch_alive("dic/arm/alive/*", lambda key, alive, _: seen.append((key, alive)))
    second = a.declare_token("dic/arm/alive/agent1")
    a.declare_token("dic/other/alive/agent1")  # another key expression: not reported
    assert seen == []  # nothing before the watcher's driver polls
    b.poll()
    assert seen == [("dic/arm/alive/agent0", True), ("dic/arm/alive/agent1", True)]
    first.undeclare()
    first.undeclare()  # twice: reported once
    second.undeclare()
    b.poll()
    assert seen[2:] == [("dic/arm/alive/agent0", False), ("dic/arm/alive/agent1", False)]
    watch.undeclare()
    a.declare_token("dic/arm/alive/agent2")
    b.poll()
    assert len(seen) == 4
