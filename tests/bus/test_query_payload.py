"""A queryable that ignores its query's payload is given none: a large payload is never copied into it."""

from dicontrol.bus.memory_bus import MemoryNetwork


def test_a_queryable_that_ignores_its_payload_is_given_none():
    """serve(..., reads_payload=False): the handler sees b"" whatever the query carries; by default it sees it."""
    net = MemoryNetwork()
    bus = net.bus("part")
    seen = []
    bus.serve("dic/arm/stats/part", lambda key, payload: seen.append(payload) or [(key, b"ok")], reads_payload=False)
    bus.serve("dic/arm/set", lambda key, payload: seen.append(payload) or [(key, b"ok")])
    assert [m.payload for m in net.bus("client").query("dic/arm/stats/part", b"x" * 1000)] == [b"ok"]
    net.bus("client").query("dic/arm/set", b"request")
    assert seen == [b"", b"request"]
