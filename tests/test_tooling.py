"""The linters configured in pyproject really run and pass."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


# mypy's cache outside the tree: a fresh clone on the same machine rechecks only what changed (its results are the
# same; the cache is keyed by each file's contents).
MYPY_CACHE = str(Path.home() / ".cache" / "dic" / "mypy")


@pytest.mark.parametrize(
    "tool", [["ruff", "check", "."], ["ruff", "format", "--check", "."], ["mypy", "--cache-dir", MYPY_CACHE]]
)
def test_tool_passes(tool):
    """ruff check, ruff format --check and mypy (packages listed in pyproject) report no problem."""
    exe = shutil.which(tool[0], path=str(Path(sys.executable).parent))
    if exe is None:
        pytest.fail(f"{tool[0]} is not installed next to {sys.executable}: install the [dev] extra")
    res = subprocess.run([exe, *tool[1:]], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-2000:]
