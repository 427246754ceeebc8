"""The pages' measured numbers are their committed result files rendered: a block that differs, a quoted file
that is missing, or a measured figure typed outside the blocks of README.md, docs/results.md,
docs/performance.md, docs/robustness.md, docs/theory.md, docs/arms.md, docs/security.md, docs/wire.md,
docs/studies.md, docs/design.md or docs/tutorial.md fails here, unless it is a target, one of the system's
inputs, or stands under a note that it is not yet rendered from a committed file, a note that names the command
that would produce one."""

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


# Figures that are the system's inputs, not measurements: the control period, the set filter's step, the
# actuators' time constant, and what a trial was given (its input).
INPUTS = re.compile(r"\b1 ms\b|0\.5 % of the way|\b2 ms actuator lag\b|time constant 2 ms|\d+ µs, the trial's input")
FIGURE = re.compile(r"\d\s?(%|ms\b|µs\b|steps/s)")  # a percentage, a duration in ms or µs, a rate in steps/s
NOTE = "not yet rendered"
PAGES = [
    "docs/performance.md",
    "docs/robustness.md",
    "docs/results.md",
    "docs/theory.md",
    "docs/arms.md",
    "docs/security.md",
    "docs/wire.md",
    "docs/studies.md",
    "docs/design.md",
    "docs/tutorial.md",
]


def _prose(page: str, root: Path = ROOT) -> list[tuple[str, bool]]:
    """The lines of ``page`` outside its rendered blocks, code blocks and code spans, each with whether it stands
    under a note that it is not yet rendered from a committed file: the note's own line, and the blank lines and
    table rows right below it (until the next line that is neither)."""
    text = BLOCK.sub("", (root / page).read_text())
    text = re.sub(r"`[^`]*`", "", re.sub(r"```.*?```", "", text, flags=re.S))
    lines, noted = [], False
    for line in text.splitlines():
        if NOTE in line.lower():
            noted = True
        elif line.strip() and not line.lstrip().startswith("|"):
            noted = False
        lines.append((line, noted))
    return lines


def _typed_figures(page: str, root: Path = ROOT) -> list[str]:
    """The lines of ``page`` outside its blocks and code that state a measured figure: one that is neither a
    target (the line says "target"), nor one of the system's inputs (INPUTS), nor under a "not yet rendered"
    note."""
    return [
        line
        for line, noted in _prose(page, root)
        if FIGURE.search(INPUTS.sub("", line)) and "target" not in line and not noted
    ]


@pytest.mark.parametrize("page", PAGES)
def test_a_page_states_no_measured_figure_outside_its_rendered_blocks(page):
    """Outside its blocks and code, a percentage, a duration in ms or µs, or a rate in steps/s is a target, one of
    the system's inputs (the 1 ms control period, the set filter's 0.5 % a step, the 2 ms actuator lag), or
    stands under a note that it is not yet rendered from a committed file, or is not there."""
    assert _typed_figures(page) == [], f"measured figures typed into {page}"


@pytest.mark.parametrize("page", PAGES)
def test_a_not_yet_rendered_note_names_the_command_that_would_render_it(page):
    """Every "not yet rendered" note of a page names, on its own line, the `dic ...` command that would produce
    the committed file it lacks."""
    raw = BLOCK.sub("", (ROOT / page).read_text())
    notes = [line for line in raw.splitlines() if NOTE in line.lower()]
    assert all("`dic " in line for line in notes), [line for line in notes if "`dic " not in line]


def test_a_noted_figure_is_allowed_and_an_unnoted_one_is_not(tmp_path):
    """The check itself: a figure under a "not yet rendered" note (its line, the table below it) passes, one in
    the paragraph after the note, or outside any note and code, is caught; a target or an input passes."""
    page = tmp_path / "docs" / "page.md"
    page.parent.mkdir()
    page.write_text(
        "This project's target is 3 %; the 2 ms actuator lag.\n"
        "\n"
        "*Not yet rendered from a committed file (`dic x` would produce one): 4.2 %.*\n"
        "\n"
        "| rate | error |\n"
        "| 50 Hz | 8.1 % |\n"
        "\n"
        "In that run it took 12 ms.\n"
        "<!-- dic:render report-run -->\n"
        "9.9 % inside a block\n"
        "<!-- /dic:render -->\n"
        "`5 %` in code, and 957 steps/s outside it.\n"
    )
    assert _typed_figures("docs/page.md", tmp_path) == [
        "In that run it took 12 ms.",
        " in code, and 957 steps/s outside it.",
    ]
