"""The fresh-clone record behind README's suite line: pytest's counts read from its summary, and the line rendered
from the record with its commit and verdict."""

import json

from dicontrol.bench.fresh_clone import pytest_counts
from dicontrol.pages.performance_blocks import suite_time


def test_pytest_counts_reads_the_closing_summary_of_either_style():
    """-q's bare line and the ruled one, several outcomes, and an output without a summary."""
    assert pytest_counts("....\n654 passed in 568.99s (0:09:28)\n") == {"passed": 654}
    assert pytest_counts("== 1 failed, 653 passed, 2 skipped in 560.1s ==\n") == {
        "failed": 1,
        "passed": 653,
        "skipped": 2,
    }
    assert pytest_counts("collected nothing") == {}


def test_the_suite_line_says_what_the_record_holds(tmp_path):
    """Minutes and seconds of the suite, the counts, the commit, and NOT both passed when one command failed."""
    record = {"commit": "abc1234", "setup_exit": 0, "setup_s": 110.0, "tests_exit": 1, "tests_s": 569.0}
    (tmp_path / "docs" / "suite").mkdir(parents=True)
    (tmp_path / "docs" / "suite" / "fresh-clone.json").write_text(
        json.dumps({**record, "counts": {"failed": 1, "passed": 653}, "cores": 2})
    )
    line = suite_time(tmp_path)
    assert "fresh clone of abc1234 on 2 cores" in line and "the suite 9 min 29 s (1 failed, 653 passed)" in line
    assert "NOT both passed" in line and "1.8 min" in line
