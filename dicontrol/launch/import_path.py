"""The import path of every process a launch starts: the folders the installed packages were imported from.

A part runs ``python -m dicontrol.cli.main`` with the interpreter of the process that launches it. Where
the packages are installed (in site-packages, or editable) that interpreter finds them anyway; where
they are imported from a source tree that is not installed, the part needs that tree on its path. Either
way the entries come from where Python found the packages, never from a file's depth in the tree, and
none of them is a folder inside a package (where ``import bus`` would find ``dicontrol/bus`` under the
name PyPI gives another project).
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

from dicontrol.common.errors import DicError

# The import packages an install holds (pyproject.toml's packages.find): the brief's four and the namespace.
TOP_PACKAGES = ("dicontrol", "joint_agent", "plant", "orchestrator", "coupler")


def package_roots() -> list[str]:
    """The folders, in order and without repeats, that hold ``TOP_PACKAGES`` (each a package's parent)."""
    roots: list[str] = []
    for name in TOP_PACKAGES:
        spec = importlib.util.find_spec(name)
        if spec is None or not spec.submodule_search_locations:
            raise DicError(f"package {name} is not importable here: install dic (./setup.sh) before launching parts")
        for location in spec.submodule_search_locations:
            root = str(Path(location).resolve().parent)
            if root not in roots:
                roots.append(root)
    return roots


def with_import_path(env: dict[str, str]) -> dict[str, str]:
    """``env`` with ``PYTHONPATH`` = the package roots, then what it held, less any folder inside a package."""
    inside = [str(Path(r) / name) for r in package_roots() for name in TOP_PACKAGES]
    kept = [
        p
        for p in env.get("PYTHONPATH", "").split(os.pathsep)
        if p and not any(Path(p).resolve().is_relative_to(folder) for folder in inside)
    ]
    entries = package_roots() + [p for p in kept if p not in package_roots()]
    return env | {"PYTHONPATH": os.pathsep.join(entries)}
