"""The README's two quick-start commands, timed in a fresh clone: `python -m dicontrol.bench.fresh_clone OUT.json`.

Clones the repository at HEAD into a temporary folder, runs ``./setup.sh`` (the install and the demo) and the
suite as the README says (``.venv/bin/python -m pytest``), and writes what each took and what pytest counted,
with the commit, to OUT.json (README.md's suite line is rendered from docs/suite/fresh-clone.json). Exit 0 only
if both commands passed.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from dicontrol.config.pd_loop_choice import usable_cores

ROOT = Path(__file__).resolve().parents[2]
SUMMARY = re.compile(r"^=*\s*(\d+ \w+(?:, \d+ \w+)*) in [0-9.]+s", re.M)


def pytest_counts(output: str) -> dict[str, int]:
    """pytest's closing counts ("654 passed, 2 skipped in 560.1s (0:09:20)" -> {"passed": 654, "skipped": 2});
    {} where the output has no summary line."""
    found = SUMMARY.findall(output)
    return {word: int(n) for n, word in re.findall(r"(\d+) (\w+)", found[-1])} if found else {}


def run(out: Path) -> dict[str, Any]:
    """Clone, set up, test; write and return the record."""
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.strip()
    with tempfile.TemporaryDirectory(prefix="dic-fresh-") as tmp:
        clone = Path(tmp) / "dic"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        t0 = time.monotonic()
        setup = subprocess.run(["./setup.sh"], cwd=clone, capture_output=True, text=True)
        t1 = time.monotonic()
        print(f"fresh clone of {commit}: setup.sh exited {setup.returncode} in {t1 - t0:.0f} s", file=sys.stderr)
        tests = subprocess.run(
            [str(clone / ".venv" / "bin" / "python"), "-m", "pytest", "-q", "-p", "no:cacheprovider"],
            cwd=clone,
            capture_output=True,
            text=True,
        )
        t2 = time.monotonic()
    record = {
        "commit": commit,
        "setup_exit": setup.returncode,
        "setup_s": round(t1 - t0, 1),
        "tests_exit": tests.returncode,
        "tests_s": round(t2 - t1, 1),
        "counts": pytest_counts(tests.stdout),
        "cores": usable_cores(),
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(record, indent=2) + "\n")
    print(tests.stdout[-3000:], file=sys.stderr)
    return record


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m dicontrol.bench.fresh_clone OUT.json")
    result = run(Path(sys.argv[1]))
    sys.exit(0 if result["setup_exit"] == 0 and result["tests_exit"] == 0 else 1)
