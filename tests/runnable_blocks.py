"""The command blocks of README.md and docs/tutorial.md, and how each is marked: run by the suite, or not, and why.

A command block is a fenced block one of whose lines starts with a command (``dic``, ``./``, ``.venv/``, ``. ``,
``zenoh``). The HTML comment right above it marks it:

- ``<!-- dic:run ATTR="..." ... -->``: meant to run as a reader pastes it (a comment after `` #`` dropped), each
  ``dic`` line with ``reduce``'s flags appended (a shorter run, or the same parts in one process); every file of
  ``shows`` (space-separated, under the folder it ran in) is then there, and the output holds ``says``. ``exit``
  lists the exit codes that count as a run (default 0).
- ``<!-- dic:not-run REASON -->``: not run, for the reason given.

tests/test_runnable_blocks_marked.py checks that every block is marked; ``python -m tests.run_runnable_blocks`` runs
the run-marked ones and checks what they show (about a minute: not yet part of the suite, which is at its target).
"""

from __future__ import annotations

import re
import shlex
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
PAGES = ("README.md", "docs/tutorial.md")
FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.S | re.M)
MARK = re.compile(r"<!--\s*dic:(run|not-run)\b(.*?)-->\s*\Z", re.S)
ATTR = re.compile(r'(\w+)="([^"]*)"')
COMMAND = re.compile(r"^(dic |\./|\.venv/|\. |zenoh )")
KNOWN = {"reduce", "shows", "says", "exit"}


@dataclass(frozen=True)
class Block:
    """One command block.

    Attributes:
        page: The page it is on, from the repository's root.
        line: Its first line's number on the page.
        text: What is inside the fence.
        mark: "run", "not-run", or None when it is not marked.
        attrs: The run marker's attributes; for not-run, {"reason": ...}.
    """

    page: str
    line: int
    text: str
    mark: str | None
    attrs: dict[str, str]

    @property
    def name(self) -> str:
        return f"{self.page}:{self.line}"

    def commands(self) -> list[list[str]]:
        """Each ``dic`` line as its arguments (after ``dic``), the marker's ``reduce`` appended."""
        reduce = shlex.split(self.attrs.get("reduce", ""))
        out = []
        for line in self.text.splitlines():
            line = re.split(r"\s+#", line, maxsplit=1)[0].strip()
            if line.startswith("dic "):
                out.append([*shlex.split(line)[1:], *reduce])
        return out

    def exit_codes(self) -> set[int]:
        return {int(c) for c in self.attrs.get("exit", "0").split(",")}


def command_blocks(page: str, root: Path = ROOT) -> list[Block]:
    """The command blocks of ``page``, each with its marker."""
    text = (root / page).read_text()
    blocks = []
    for m in FENCE.finditer(text):
        body = m.group(1)
        if not any(COMMAND.match(line.strip()) for line in body.splitlines()):
            continue
        before = text[: m.start()].rstrip("\n")
        last = before.rsplit("\n", 1)[-1]
        mark = MARK.search(last)
        kind, attrs = (None, {}) if mark is None else (mark.group(1), dict(ATTR.findall(mark.group(2))))
        if kind == "not-run":
            attrs = {"reason": mark.group(2).strip()}
        blocks.append(Block(page, text[: m.start()].count("\n") + 1, body, kind, attrs))
    return blocks


def every_block() -> list[Block]:
    return [b for page in PAGES for b in command_blocks(page)]
