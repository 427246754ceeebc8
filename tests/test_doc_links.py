"""Every relative link in the README and docs/ leads to a file that is in the repository."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def test_every_relative_link_in_the_documentation_exists():
    """Every relative link in the README, deploy/README.md and docs/ leads to a file that exists."""
    pages = [ROOT / "README.md", ROOT / "deploy" / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    broken = []
    for page in pages:
        for target in LINK.findall(page.read_text()):
            if "://" in target or target.startswith("mailto:"):
                continue
            if not (page.parent / target).exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert not broken, broken


TEST_PATH = re.compile(r"\btests/[A-Za-z0-9_/]+\.py(?:::[A-Za-z0-9_]+)?")


def test_every_test_the_documentation_names_exists():
    """Every `tests/...py` (and `::test_name`) that the README, docs/ or the code names is a file, and a test
    in it: a page that cites a test moved or renamed since is caught."""
    pages = [ROOT / "README.md", ROOT / "deploy" / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]
    for package in ("dicontrol", "coupler", "joint_agent", "plant", "orchestrator", "tests"):
        pages += sorted((ROOT / package).rglob("*.py"))
    dead = []
    for page in pages:
        for cited in set(TEST_PATH.findall(page.read_text())):
            path, _, name = cited.partition("::")
            if not (ROOT / path).is_file():
                dead.append(f"{page.relative_to(ROOT)}: {cited}")
            elif name and f"def {name}(" not in (ROOT / path).read_text():
                dead.append(f"{page.relative_to(ROOT)}: {cited} (no such test)")
    assert not dead, dead
