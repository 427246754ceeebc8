"""Run the run-marked command blocks of README.md and docs/tutorial.md as a reader pastes them, at the reduced size
their marker gives (tests/runnable_blocks.py), and check that each shows its files and says its words.

``python -m tests.run_runnable_blocks`` (about a minute on 2 cores); exit 0 when every block passes. Not part of the
suite yet: the suite is at its 10-minute target without it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

from tests.runnable_blocks import ROOT, Block, every_block


def problems(block: Block, folder: Path) -> list[str]:
    """What ``block``, run in ``folder``, does not do that its marker says (empty: it passes)."""
    (folder / "docs").symlink_to(ROOT / "docs")  # the pages' paths are the repository's
    said = ""
    for args in block.commands():
        run = subprocess.run(
            [sys.executable, "-m", "dicontrol.cli.main", *args],
            cwd=folder,
            capture_output=True,
            text=True,
            timeout=300,
            env={**os.environ, "PYTHONUNBUFFERED": "1"},
        )
        said += run.stdout + run.stderr
        if run.returncode not in block.exit_codes():
            return [f"dic {' '.join(args)} exited {run.returncode}: {said[-1500:]}"]
    out = []
    for shown in block.attrs.get("shows", "").split():
        path = folder / shown
        if not path.is_file() or path.stat().st_size <= (10_000 if path.suffix == ".png" else 100):
            out.append(f"{shown} is not there, or too small to be what the page says")
    if block.attrs.get("says", "") not in said:
        out.append(f"the output does not say {block.attrs.get('says')!r}")
    return out


def main() -> int:
    failed = 0
    for block in (b for b in every_block() if b.mark == "run"):
        with tempfile.TemporaryDirectory() as tmp:
            found = problems(block, Path(tmp))
        print(f"{'PASS' if not found else 'FAIL'}  {block.name}", *found, sep="\n  ", flush=True)
        failed += bool(found)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
