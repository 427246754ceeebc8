"""A launched part imports dic's packages by their installed names only, from wherever it is started."""

import json
import os
import sys

from dicontrol.launch.import_path import TOP_PACKAGES, package_roots
from dicontrol.launch.launcher import System, part_environment

PROBE = """
import importlib, importlib.util, json, os, sys
import dicontrol
here = os.path.dirname(dicontrol.__file__)
subpackages = sorted(n for n in os.listdir(here) if os.path.isfile(os.path.join(here, n, '__init__.py')))
shadowed = {}
for name in subpackages:
    spec = importlib.util.find_spec(name)
    shadowed[name] = spec.origin if spec is not None else None
importlib.import_module('dicontrol.bus.interface')
print(json.dumps({'subpackages': subpackages, 'shadowed': shadowed,
                  'tops': {n: importlib.util.find_spec(n).submodule_search_locations[0] for n in TOPS}}))
""".replace("TOPS", repr(TOP_PACKAGES))


def test_a_part_started_by_the_launcher_cannot_import_the_subpackages_by_their_pypi_names(tmp_path, monkeypatch):
    """Spawned as the launcher spawns parts, from a folder outside the tree: `import bus` finds nothing of ours,
    `import dicontrol.bus` works, and every top-level package comes from the tree this test imported."""
    monkeypatch.chdir(tmp_path)  # the current folder (on a child's path) is not the repository
    log = tmp_path / "probe.log"
    system = System("tcp/127.0.0.1:0", log_file=open(log, "wb"), env=part_environment())
    system.spawn("probe", [sys.executable, "-c", PROBE])
    assert system.procs["probe"].wait(timeout=60) == 0, log.read_text()
    system.stop()
    seen = json.loads(log.read_text().strip().splitlines()[-1])
    assert {"bus", "common", "security", "launch"} <= set(seen["subpackages"])
    ours = os.path.dirname(sys.modules["dicontrol"].__file__)
    leaks = {n: o for n, o in seen["shadowed"].items() if o is not None and o.startswith(ours)}
    assert not leaks, f"a part imports dic's subpackages under bare names: {leaks}"
    for name in TOP_PACKAGES:
        assert os.path.dirname(seen["tops"][name]) in package_roots()


def test_the_import_path_holds_the_package_roots_first_and_no_folder_inside_a_package():
    """PYTHONPATH = where the packages were found, then the caller's entries, less any folder inside a package."""
    root = package_roots()[0]
    env = part_environment({"PYTHONPATH": os.pathsep.join([os.path.join(root, "dicontrol"), "/opt/elsewhere"])})
    entries = env["PYTHONPATH"].split(os.pathsep)
    assert entries[: len(package_roots())] == package_roots()
    assert "/opt/elsewhere" in entries and os.path.join(root, "dicontrol") not in entries
