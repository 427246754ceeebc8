"""Which code a study point ran: a hash of the installed packages' sources and models, and the git commit."""

from __future__ import annotations

import functools
import hashlib
import subprocess
from pathlib import Path

from dicontrol.launch.import_path import TOP_PACKAGES, package_roots


@functools.cache
def code_version() -> str:
    """sha256 (16 hex digits) over every source and model file of the install, by path and content: two
    processes that agree on it run the same code, whatever their folders or commits."""
    digest = hashlib.sha256()
    for root in package_roots():
        for name in TOP_PACKAGES:
            folder = Path(root) / name
            if not folder.is_dir():
                continue
            for path in sorted(p for p in folder.rglob("*") if p.suffix in (".py", ".xml") and p.is_file()):
                digest.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


@functools.cache
def commit() -> str:
    """The git commit of the source tree (``-dirty`` when it has changes), or "" where there is no repository."""
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--abbrev=7"],
            cwd=package_roots()[0],
            capture_output=True,
            text=True,
            timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return ""
    return out.stdout.strip() if out.returncode == 0 else ""
