"""The one session a part follows for a role: the first valid sender is followed and another is refused and
counted with a reason; a vanished token releases it without following the session that left; a token back, or
another session's messages alone for a while, lead to the part in its place."""

from dicontrol.runtime.sender_lock import SenderLock


def test_the_first_sender_is_followed_and_another_refused():
    """Locks onto the first named session; a second session, or one naming none once locked, is refused with the
    two sessions named and counted, as long as the followed one keeps sending between them."""
    lock = SenderLock("plant", switch_after=3)
    assert lock.check(None) is None and lock.source is None  # unnamed before any lock: taken, no lock
    assert lock.check("a1") is None and lock.source == "a1"
    for _ in range(10):  # interleaved with the followed one's: never three in a row
        assert lock.check("a1") is None
        assert lock.check("b2") == "from a second plant (session b2; this part follows the plant of session a1)"
    assert "a sender that names no session" in lock.check(None)
    assert lock.refused == 11 and lock.others == ("b2",) and lock.switches == 0


def test_a_vanished_token_releases_the_lock_but_the_session_that_left_stays_refused_until_it_is_back():
    """After the token vanishes, a late message of the session that left is refused (not followed), the next
    session is followed; when the token appears again, the old session may be followed again (a reconnect)."""
    lock = SenderLock("plant", switch_after=3)
    lock.check("a1")
    lock.vanished()
    assert lock.check("a1") == "from the plant that left (session a1)" and lock.source is None
    assert lock.check("c3") is None and lock.source == "c3"
    reconnect = SenderLock("orchestrator", switch_after=3)
    reconnect.check("a1")
    reconnect.vanished()
    reconnect.appeared()  # the same session back after a router restart
    assert reconnect.check("a1") is None and reconnect.source == "a1"


def test_another_sessions_messages_alone_make_it_the_one_followed():
    """With the followed session silent (gone without its token vanishing, e.g. two plants on one token key, or a
    late message of the old one followed), switch_after valid messages in a row from one other session make it
    followed: the ones before are refused, the one that completes the run is taken."""
    lock = SenderLock("plant", switch_after=3)
    lock.check("a1")
    assert lock.check("b2") is not None and lock.check("b2") is not None
    assert lock.check("b2") is None and lock.source == "b2" and lock.switches == 1
    assert lock.check("a1") is not None  # the old one is now the stranger
