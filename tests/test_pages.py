"""The pages' measured numbers are their committed result files rendered: a block that differs, a quoted file
that is missing, or a measured figure typed outside the blocks of README.md, docs/results.md,
docs/performance.md or docs/robustness.md fails here."""

import json
import re
import shutil
from pathlib import Path

import pytest

from dicontrol.common.errors import DicError
from dicontrol.pages.render import BLOCK, pages, render_text, stale

ROOT = Path(__file__).resolve().parent.parent


def test_every_rendered_block_of_every_page_is_its_result_files_rendered():
    """`python -m dicontrol.pages.render --check` has nothing to say: no page is stale."""
    assert stale(ROOT) == [], "stale pages: run `python -m dicontrol.pages.render`"
    assert any(BLOCK.search(p.read_text()) for p in pages(ROOT))  # there are blocks to check


def test_a_block_follows_its_result_file(tmp_path):
    """Change one number of the committed report: README's block renders it; a missing file is an error."""
    root = tmp_path / "repo"
    (root / "docs" / "report").mkdir(parents=True)
    report = json.loads((ROOT / "docs" / "report" / "report.json").read_text())
    report["planar3r"]["static"]["with_decoupler"]["error_vs_desired"] = 0.123456
    (root / "docs" / "report" / "report.json").write_text(json.dumps(report))
    block = "<!-- dic:render report-summary -->\nold\n<!-- /dic:render -->\n"
    assert "| planar3r | 12.35 % |" in render_text(block, root)
    shutil.rmtree(root / "docs" / "report")
    with pytest.raises(DicError, match="docs/report/report.json, which cannot be read"):
        render_text(block, root)
    with pytest.raises(DicError, match="unknown rendered block 'nonsense'"):
        render_text("<!-- dic:render nonsense -->\n<!-- /dic:render -->", root)


def test_the_readme_states_no_measured_figure_outside_its_rendered_blocks():
    """Outside the blocks and the code, a percentage is only a target, and no duration in ms appears."""
    text = re.sub(r"```.*?```", "", BLOCK.sub("", (ROOT / "README.md").read_text()), flags=re.S)
    for line in text.splitlines():
        if re.search(r"\d\s?%", line):
            assert "target" in line, f"a measured figure typed into README.md: {line!r}"
        assert not re.search(r"\d\s?ms\b", line), f"a measured duration typed into README.md: {line!r}"


def test_the_results_page_states_no_measured_percentage_outside_its_rendered_blocks():
    """docs/results.md outside its blocks and code: a percentage is a target, or stands under the note that it is
    not yet rendered from a committed file (on the note's own line, or in the table right below it)."""
    text = BLOCK.sub("", (ROOT / "docs" / "results.md").read_text())
    text = re.sub(r"`[^`]*`", "", re.sub(r"```.*?```", "", text, flags=re.S))
    noted = False  # under a "not yet rendered" note: until the next line that is neither blank nor a table row
    for line in text.splitlines():
        if "not yet rendered" in line.lower():
            noted = True
            continue
        if line.strip() and not line.lstrip().startswith("|"):
            noted = False
        if re.search(r"\d\s?%", line) and not noted:
            assert "target" in line, f"a measured figure typed into docs/results.md: {line!r}"


# Figures that are the system's inputs, not measurements: the control period and the set filter's step.
INPUTS = re.compile(r"\b1 ms\b|0\.5 % of the way")


@pytest.mark.parametrize("page", ["docs/performance.md", "docs/robustness.md"])
def test_a_page_states_no_measured_figure_outside_its_rendered_blocks(page):
    """Outside its blocks and code, a percentage, a duration in ms or µs, or a rate in steps/s is a target or one
    of the system's inputs (the 1 ms control period, the set filter's 0.5 % a step), or is not there."""
    text = BLOCK.sub("", (ROOT / page).read_text())
    text = re.sub(r"`[^`]*`", "", re.sub(r"```.*?```", "", text, flags=re.S))
    for line in text.splitlines():
        if re.search(r"\d\s?(%|ms\b|µs\b|steps/s)", INPUTS.sub("", line)):
            assert "target" in line, f"a measured figure typed into {page}: {line!r}"
