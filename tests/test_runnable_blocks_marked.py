"""Every command block of README.md and docs/tutorial.md says whether the suite runs it, and a run marker says what
it shows (tests/runnable_blocks.py: the markers)."""

from tests.runnable_blocks import KNOWN, every_block


def test_every_command_block_is_marked_run_or_not_run_with_a_reason():
    """No command block without a marker; a not-run marker gives its reason."""
    blocks = every_block()
    assert any(b.mark == "run" for b in blocks) and any(b.page == "docs/tutorial.md" for b in blocks)
    assert [b.name for b in blocks if b.mark is None] == []
    assert [b.name for b in blocks if b.mark == "not-run" and len(b.attrs["reason"]) < 10] == []


def test_a_run_marker_names_only_known_attributes_and_what_its_block_shows():
    """A run marker's attributes are reduce, shows, says and exit; it has at least one of shows and says, and a
    dic command to run."""
    for b in every_block():
        if b.mark == "run":
            assert set(b.attrs) <= KNOWN, (b.name, set(b.attrs) - KNOWN)
            assert "shows" in b.attrs or "says" in b.attrs, b.name
            assert b.commands(), b.name
