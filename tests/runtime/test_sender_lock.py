"""The one session a part follows for a role: the first valid sender is followed, another is refused and counted
with a reason, a release lets the next one be followed."""

from dicontrol.runtime.sender_lock import SenderLock


def test_the_first_sender_is_followed_and_another_refused_until_released():
    """Locks onto the first named session; a second session, or one naming none once locked, is refused with the
    two sessions named and counted; after a release (the role's token vanished) the next session is followed."""
    lock = SenderLock("plant")
    assert lock.check(None) is None and lock.source is None  # unnamed before any lock: taken, no lock
    assert lock.check("a1") is None and lock.source == "a1"
    assert lock.check("a1") is None
    why = lock.check("b2")
    assert why == "from a second plant (session b2; this part follows the plant of session a1)"
    assert "a sender that names no session" in lock.check(None)
    assert lock.check("b2") is not None and lock.refused == 3 and lock.others == ("b2",)
    lock.release()
    assert lock.check("b2") is None and lock.source == "b2" and lock.check("a1") is not None
