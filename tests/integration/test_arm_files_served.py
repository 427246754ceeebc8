"""An imported arm across hosts: only the orchestrator's host has the arm's settings and model files; the
plant and the agents, started where no such file is, get them from the served configuration (written into
their cache, checked against the served hash) and run the arm."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from dicontrol.launch.launcher import free_tcp_endpoint, wait_for_tcp
from dicontrol.model.robots import get_robot

pytestmark = pytest.mark.integration


def test_parts_without_the_arms_files_run_it_from_the_served_copy(tmp_path):
    """Plant and agents on a host without the arm's files run it from the served copy, cached there, for every step."""
    here, elsewhere, cache = tmp_path / "orchestrator-host", tmp_path / "other-host", tmp_path / "cache"
    (here / "arms").mkdir(parents=True)
    elsewhere.mkdir()
    shutil.copy(get_robot("planar2r").model_path, here / "arms" / "two.xml")
    (here / "arms" / "two.yaml").write_text(
        yaml.safe_dump(
            {
                "name": "two",
                "model": "two.xml",
                "ee_site": "ee",
                "task": ["x", "z"],
                "q0": [0.5, -1.3],
                "stiffness": [400.0, 250.0],
            }
        )
    )
    endpoint = free_tcp_endpoint()
    env = dict(os.environ, DIC_MODEL_CACHE=str(cache), PYTHONUNBUFFERED="1")

    def dic(cwd: Path, *args: str, log: str) -> subprocess.Popen:
        return subprocess.Popen(
            [sys.executable, "-m", "dicontrol.cli.main", *args],
            cwd=cwd,
            env=env,
            stdout=(tmp_path / log).open("w"),
            stderr=subprocess.STDOUT,
        )

    parts = [dic(here, "router", "--listen", endpoint, log="router.log")]
    try:
        wait_for_tcp(endpoint, 30.0, parts[0])
        parts.append(
            dic(
                here,
                "orchestrator",
                "--connect",
                endpoint,
                "--robot",
                "arms/two.yaml",
                "--duration",
                "1.0",
                log="orchestrator.log",
            )
        )
        plant = dic(elsewhere, "plant", "--connect", endpoint, log="plant.log")
        agents = [
            dic(elsewhere, "agent", "--joint", str(j), "--connect", endpoint, log=f"agent{j}.log") for j in (0, 1)
        ]
        parts += [plant, *agents]
        assert plant.wait(timeout=120) == 0, (tmp_path / "plant.log").read_text()[-3000:]
    finally:
        for p in parts:
            if p.poll() is None:
                p.terminate()
        for p in parts:
            p.wait(timeout=30)
    assert "plant finished: 1000 steps" in (tmp_path / "plant.log").read_text()
    for j in (0, 1):  # each agent computed every step of the run (stopped by the test, as dic up stops them)
        assert f"agent {j} down after 1001 steps" in (tmp_path / f"agent{j}.log").read_text()
    copies = sorted(p.name for p in cache.glob("arm-*/*"))
    assert copies == ["two.xml", "two.yaml"]
    assert not (elsewhere / "arms").exists()
