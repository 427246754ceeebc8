"""Impairment specs and fates: parsing with clear errors, seeded draws, distributions, order, counts."""

import statistics

import pytest

from dicontrol.bus.impaired_bus import ImpairedBus
from dicontrol.bus.memory_bus import MemoryNetwork
from dicontrol.config.impairments import ImpairmentError, LinkImpairment, Stream, parse_rule, parse_rules_file, resolve


def test_specs_parse_to_rules_and_later_rules_override_earlier_fields():
    """The issue's examples parse; a rule on one pair adds to the rule on every pair."""
    r1 = parse_rule("angle:delay=20ms,jitter=5ms")
    r2 = parse_rule("angle:2->0:loss=5%")
    assert r1.values == {"delay_s": 0.02, "jitter_s": 0.005}
    assert (r2.src, r2.dst, r2.values) == (2, 0, {"loss": 0.05})
    assert parse_rule("cmd:1:delay=2ms").src == 1
    r4 = parse_rule("sense:*:loss=1%,burst=5")
    assert r4.src is None and r4.values == {"loss": 0.01, "burst": 5.0}
    both = resolve((r1, r2), "angle", 2, 0)
    assert both == LinkImpairment(delay_s=0.02, jitter_s=0.005, loss=0.05)
    assert resolve((r1, r2), "angle", 1, 0).loss == 0.0


@pytest.mark.parametrize(
    "spec, message",
    [
        ("radio:delay=1ms", "unknown link 'radio'; valid links: sense, cmd, angle, gains, wrench, state"),
        ("angle:delay=-1ms", "delay must not be negative, got '-1ms'"),
        ("angle:jitter=-0.5 s", "jitter must not be negative"),
        ("angle:delay=20", "with its unit (us, ms or s)"),
        ("angle:loss=150%", "loss must lie between 0 and 100 %"),
        ("angle:2:loss=1%", "selector is SRC->DST"),
        ("wrench:1:delay=1ms", "the wrench link has no selector"),
        (
            "cmd:speed=3",
            "unknown impairment field 'speed'; valid fields: delay, jitter, dist, loss, burst, dup, reorder",
        ),
        ("angle:dist=cauchy", "valid: uniform, normal"),
        ("angle:loss=90%,burst=2", "cannot be reached with bursts of 2 messages"),
        ("angle", "LINK[:SELECTOR]:FIELD=VALUE"),
    ],
)
def test_bad_specs_are_refused_naming_what_is_valid(spec, message):
    """Each malformed spec is refused with a message naming what would have been valid."""
    with pytest.raises(ImpairmentError, match=None) as exc:
        parse_rule(spec)
    assert message in str(exc.value)


def test_rules_come_from_yaml_and_json_files(tmp_path):
    """A file holds the same fields; a wrong entry is refused with its index."""
    y = tmp_path / "imp.yaml"
    y.write_text("impairments:\n  - link: angle\n    selector: 2->0\n    delay: 10ms\n    loss: 5%\n")
    (rule,) = parse_rules_file(y)
    assert (rule.link, rule.src, rule.dst, rule.values) == ("angle", 2, 0, {"delay_s": 0.01, "loss": 0.05})
    j = tmp_path / "imp.json"
    j.write_text('[{"link": "cmd", "selector": "1", "delay": "2ms"}, {"link": "nope", "delay": "1ms"}]')
    with pytest.raises(ImpairmentError, match="entry 1"):
        parse_rules_file(j)


def _fates(imp, n, seed=1):
    s = Stream(imp, seed, "angle/1/0")
    return s, [s.fate() for _ in range(n)]


def test_same_seed_same_fates_other_seed_other_fates():
    """The same seed draws the same fates and another seed other fates."""
    imp = LinkImpairment(delay_s=0.01, jitter_s=0.005, loss=0.1, dup=0.05)
    assert _fates(imp, 500, 7)[1] == _fates(imp, 500, 7)[1]
    assert _fates(imp, 500, 7)[1] != _fates(imp, 500, 8)[1]


def test_bernoulli_and_bursty_losses_have_their_mean_rate_and_burst_length():
    """10 % loss either way; Gilbert-Elliott bursts average 5 messages, Bernoulli ones about 1.1."""
    n = 60_000
    for burst, expected_len in ((None, 1 / 0.9), (5.0, 5.0)):
        s, fates = _fates(LinkImpairment(loss=0.1, burst=burst), n)
        lost = [not f for f in fates]
        assert abs(sum(lost) / n - 0.1) < 0.01
        runs, run = [], 0
        for x in lost:
            if x:
                run += 1
            elif run:
                runs.append(run)
                run = 0
        assert abs(statistics.mean(runs) - expected_len) / expected_len < 0.1
        assert s.dropped == sum(lost) and s.sent == n


@pytest.mark.parametrize("dist", ["uniform", "normal"])
def test_jitter_stays_within_its_bound_around_the_delay(dist):
    """Jittered delays stay within the bound around the delay, with its mean and the spread of their distribution."""
    s, fates = _fates(LinkImpairment(delay_s=0.01, jitter_s=0.004, dist=dist), 20_000)
    delays = [f[0] for f in fates]
    assert 0.006 <= min(delays) and max(delays) <= 0.014
    assert abs(statistics.mean(delays) - 0.01) < 2e-4
    spread = statistics.pstdev(delays)
    # uniform on +-4 ms: sd 2.31 ms; normal with sd 4/3 ms, clipped at 3 sd
    assert abs(spread - (0.004 / 3**0.5 if dist == "uniform" else 0.004 / 3)) < 1.5e-4


def _impaired_pair(rule_specs, seed=3, unit_s=1e-3):
    net = MemoryNetwork()
    sender, raw = net.bus("agent1"), net.bus("agent0")
    rules = tuple(parse_rule(s) for s in rule_specs)
    bus = ImpairedBus(raw, rules, seed, lambda key: ("angle", 1, 0), unit_s)
    got = []
    bus.subscribe("a", lambda m: got.append(m.stamp))
    return net, sender.publisher("a"), bus, got


def test_lockstep_delays_count_in_steps_and_keep_order_unless_reordering_is_allowed():
    """A sample stamped k is delivered at step k + d; without reordering never before an earlier one."""
    for reorder, must_be_sorted in (("no", True), ("yes", False)):
        net, pub, bus, got = _impaired_pair([f"angle:delay=10ms,jitter=8ms,reorder={reorder}"])
        for k in range(400):
            pub.put(b"", stamp=k)
            net.pump()
            bus.advance_to_step(k)
        bus.advance_to_step(10_000)
        assert sorted(got) == list(range(400))
        assert (got == sorted(got)) is must_be_sorted
        counts = bus.counters()["angle/1/0"]
        assert counts["delivered"] == 400 and counts["dropped"] == 0
        assert (counts["late"] > 0) is (not must_be_sorted)


def test_held_messages_still_count_as_passed_and_resends_are_ignored():
    """passed() sees a held or dropped message at once (lockstep waits on it); a resend of it is not delivered."""
    net, pub, bus, got = _impaired_pair(["angle:delay=5ms"])
    pub.put(b"", stamp=0)
    net.pump()
    assert got == [] and bus.passed("a") == 0
    bus.advance_to_step(4)
    assert got == []
    bus.advance_to_step(5)
    assert got == [0]
    pub.put(b"again", stamp=0)
    net.pump()
    bus.advance_to_step(100)
    assert got == [0] and bus.counters()["angle/1/0"]["sent"] == 1


def test_every_key_maps_to_its_link_as_its_receiver_sees_it():
    """sense/cmd/gains name their joint; angles name sender and receiver (not impaired for the orchestrator)."""
    from dicontrol.protocol.keys import Keys

    k = Keys("arm")
    assert k.link_of(k.sense(2), "agent2") == ("sense", 2, None)
    assert k.link_of(k.cmd(1), "plant") == ("cmd", 1, None)
    assert k.link_of(k.gains(0), "agent0") == ("gains", 0, None)
    assert k.link_of(k.angle(2), "agent0") == ("angle", 2, 0)
    assert k.link_of(k.angle(2), "orchestrator") is None
    assert k.link_of(k.plant_wrench, "plant") == ("wrench", None, None)
    assert k.link_of(k.plant_state, "client") == k.link_of(k.plant_ee, "client") == ("state", None, None)
    assert k.link_of(k.config, "agent0") is None


def test_the_state_link_delays_state_and_pose_apart_in_the_observers_steps():
    """state:delay=3ms on a client: plant/state and plant/ee of step k both arrive at step k + 3, counted apart."""
    from dicontrol.protocol.keys import Keys

    keys = Keys("arm")
    net = MemoryNetwork()
    plant, raw = net.bus("plant"), net.bus("client")
    bus = ImpairedBus(raw, (parse_rule("state:delay=3ms"),), 0, lambda key: keys.link_of(key, "client"), 1e-3)
    got = []
    for key in (keys.plant_state, keys.plant_ee):
        bus.subscribe(key, lambda m: got.append((m.key.rsplit("/", 1)[1], m.stamp, bus.now)))
    pubs = [plant.publisher(keys.plant_state), plant.publisher(keys.plant_ee)]
    for k in range(10):
        for p in pubs:
            p.put(b"", stamp=k)
        net.pump()
        bus.advance_to_step(bus.passed(keys.plant_state))
    assert [(name, s) for name, s, _ in got] == [(n, s) for s in range(7) for n in ("state", "ee")]
    assert all(now == s + 3 for _, s, now in got)
    assert set(bus.counters()) == {"state/state", "state/ee"}


def test_rules_are_checked_once_combined_and_the_delay_bound_covers_every_pair():
    """90 % loss from one rule and bursts of 5 from another cannot be met together: refused, not drawn wrong.
    The carry-forward bound takes the worst combined delay of any peer pair (30 ms + 10 ms jitter on 2->0)."""
    from dicontrol.bus.impaired_bus import delay_allowance_steps

    with pytest.raises(ImpairmentError, match="cannot be reached with bursts of 5"):
        resolve((parse_rule("sense:loss=90%"), parse_rule("sense:burst=5")), "sense", 0, None)
    rules = (parse_rule("angle:*->0:delay=30ms"), parse_rule("angle:2->*:jitter=10ms"))
    assert delay_allowance_steps(rules, "angle", 1e-3, 3) == 40


def test_in_real_time_a_message_due_on_arrival_is_delivered_at_once():
    """unit_s None (wall clock): with loss only, a command is handed over when it arrives, not a tick later."""
    net, pub, bus, got = _impaired_pair(["angle:loss=1%"], unit_s=None)
    for k in range(50):
        pub.put(b"", stamp=k)
        net.pump()
    assert len(got) >= 45 and got == sorted(got)


def test_a_rejected_message_does_not_count_as_passed():
    """A handler returning False (a rejection) leaves passed() where it was: a bogus stamp moves no clock."""
    net = MemoryNetwork()
    a, b = net.bus("a"), net.bus("b")
    b.subscribe("k", lambda m: m.payload == b"ok" or False)
    pub = a.publisher("k")
    pub.put(b"ok", stamp=3)
    pub.put(b"bogus", stamp=10**9)
    net.pump()
    assert b.passed("k") == 3
