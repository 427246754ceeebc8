"""`dic study` as a user runs it: a local Dask cluster, a rerun that runs nothing, Ctrl-C and resume, and a real
cluster (a scheduler and workers started as separate commands) giving the local table bit for bit."""

import csv
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from dicontrol.launch.import_path import TOP_PACKAGES, package_roots
from dicontrol.launch.launcher import free_tcp_endpoints

pytestmark = pytest.mark.integration

DIC = [sys.executable, "-m", "dicontrol.cli.main"]
DASK = [str(Path(sys.executable).parent / "dask")]
STUDY = """
experiment: step-response
robot: planar2r
axes:
  impair: ["angle:delay=0ms", "angle:delay=30ms"]
  pd-loop: [agent, drive]
"""
METRIC_COLUMNS = (
    "point",
    "impair",
    "pd-loop",
    "seed",
    "passed",
    "stable",
    "rms_error",
    "stable_predicted",
    "growth_predicted_per_s",
    "key",
)


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path) as fh:
        return list(csv.DictReader(fh))


def _study(tmp_path: Path, text: str = STUDY) -> Path:
    path = tmp_path / "study.yaml"
    path.write_text(text)
    return path


def _session_alive(sid: int) -> list[str]:
    """Processes of session ``sid`` still running (their command lines)."""
    alive = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            if int(fields[3]) == sid and fields[0] != "Z":
                alive.append((stat.parent / "cmdline").read_bytes().replace(b"\0", b" ").decode()[:120])
        except (OSError, IndexError, ValueError):
            continue
    return alive


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    """The small study run once on a local cluster of two workers: (study file, output folder, the run)."""
    tmp = tmp_path_factory.mktemp("study")
    path = _study(tmp)
    run = subprocess.run(
        [*DIC, "study", str(path), "--out", str(tmp / "out"), "--jobs", "2"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    return path, tmp / "out", run


def test_a_study_gives_the_table_and_the_page_with_its_figures(local_run):
    """Four points: a row each with the axes, the measured RMS and the model's verdict; study.md shows figures."""
    _, out, run = local_run
    assert run.returncode == 0, run.stderr[-3000:]
    rows = _rows(out / "results.csv")
    assert [(r["impair"], r["pd-loop"]) for r in rows] == [
        ("angle:delay=0ms", "agent"),
        ("angle:delay=0ms", "drive"),
        ("angle:delay=30ms", "agent"),
        ("angle:delay=30ms", "drive"),
    ]
    for r in rows:
        assert r["error"] == "" and 0 < float(r["rms_error"]) < 1 and r["stable_predicted"] in ("true", "false")
        assert r["stable"] == "true"
    # Delay makes the response worse, on both splits: the numbers are measured, not copied.
    assert float(rows[2]["rms_error"]) > float(rows[0]["rms_error"])
    assert float(rows[3]["rms_error"]) > float(rows[1]["rms_error"])
    page = (out / "study.md").read_text()
    figures = [line[line.index("(") + 1 : -1] for line in page.splitlines() if line.startswith("![")]
    assert len(figures) == 3 and all((out / f).stat().st_size > 5000 for f in figures)
    assert "4 of 4 points (4 run now, 0 from earlier runs)" in run.stdout
    # By default one point, drawn at random, ran again over real processes: the same metrics, bit for bit.
    import json

    verification = json.loads((out / "verification.json").read_text())
    assert verification["passed"] and len(verification["checks"]) == 1, verification
    (check,) = verification["checks"]
    assert check["distributed"] == check["in_process"] and check["in_process"]["rms_error"] > 0
    assert "1 of 1 points drawn at random" in run.stdout and "gave the same metrics bit for bit" in page


def test_a_point_in_a_study_is_the_experiment_run_in_process(local_run):
    """The study's RMS of a point is what the experiment's own code measures for those options, bit for bit."""
    from pathlib import Path as P

    from dicontrol.experiments.step_response import measure_step_response
    from dicontrol.studies.study_file import load_study, parse_point

    path, out, _ = local_run
    point = load_study(path).points[3]
    _, cfg = parse_point("step-response", point.argv)
    direct = measure_step_response(cfg, P(out) / "direct", in_process=True)
    assert float(_rows(out / "results.csv")[3]["rms_error"]) == direct.rms_error


def test_a_rerun_runs_no_point_and_gives_the_same_table(local_run, tmp_path):
    """Every point is stored under its key: the same command again runs nothing and writes the same rows."""
    path, out, _ = local_run
    before = _rows(out / "results.csv")
    again = subprocess.run([*DIC, "study", str(path), "--out", str(out)], capture_output=True, text=True, timeout=120)
    assert again.returncode == 0, again.stderr[-2000:]
    assert "4 already in" in again.stderr and "0 to run" in again.stderr
    assert "again over real processes" not in again.stderr  # the verified point is read back, not run again
    assert _rows(out / "results.csv") == before


def test_ctrl_c_stops_within_seconds_keeps_the_finished_points_and_a_rerun_runs_only_the_rest(tmp_path):
    """SIGINT in the middle: exit 130 within 10 s, no process of the study left, the finished points kept; the
    rerun runs only the missing ones."""
    text = STUDY + "seeds: [1, 2]\n"  # 8 points
    path, out = _study(tmp_path, text), tmp_path / "out"
    proc = subprocess.Popen(
        [*DIC, "study", str(path), "--out", str(out), "--jobs", "1", "--verify-distributed", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    points = out / "points"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and len(list(points.glob("*.json"))) < 2:
        time.sleep(0.2)
    kept_before = len(list(points.glob("*.json")))
    assert kept_before >= 2, proc.communicate(timeout=30)
    os.killpg(proc.pid, signal.SIGINT)  # a terminal's Ctrl-C reaches the whole group
    t0 = time.monotonic()
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and time.monotonic() - t0 < 10, err[-2000:]
    time.sleep(0.5)
    assert not _session_alive(proc.pid), _session_alive(proc.pid)
    kept = len(list(points.glob("*.json")))
    assert 2 <= kept < 8
    rerun = subprocess.run(
        [*DIC, "study", str(path), "--out", str(out), "--jobs", "2", "--verify-distributed", "0"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert rerun.returncode == 0, rerun.stderr[-2000:]
    assert f"{kept} already in" in rerun.stderr and f"{8 - kept} to run" in rerun.stderr
    assert f"8 of 8 points ({8 - kept} run now, {kept} from earlier runs)" in rerun.stdout


def _other_code(tmp_path: Path) -> Path:
    """A copy of the packages with one line changed: a worker importing it runs other code."""
    root = tmp_path / "other-code"
    for name in TOP_PACKAGES:
        shutil.copytree(Path(package_roots()[0]) / name, root / name, ignore=shutil.ignore_patterns("__pycache__"))
    (root / "coupler" / "__init__.py").write_text((root / "coupler" / "__init__.py").read_text() + "\n# changed\n")
    return root


def test_a_real_cluster_gives_the_local_table_and_refuses_a_worker_with_other_code(local_run, tmp_path):
    """`dask scheduler` and three `dask worker` commands on loopback: the two with this code run the points (both
    of them), the one with changed code is refused by name; the metric columns equal the local run's."""
    path, local_out, _ = local_run
    (endpoint,) = free_tcp_endpoints(1)
    port = endpoint.rsplit(":", 1)[1]
    address = f"tcp://127.0.0.1:{port}"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(package_roots()))
    procs = [
        subprocess.Popen(
            [*DASK, "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
    ]
    worker = [*DASK, "worker", address, "--host", "127.0.0.1", "--nthreads", "1", "--no-dashboard", "--no-nanny"]
    try:
        time.sleep(1.0)
        for name in ("one", "two"):
            procs.append(
                subprocess.Popen(
                    [*worker, "--name", name],
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.DEVNULL,
                    start_new_session=True,
                )
            )
        other = dict(env, PYTHONPATH=str(_other_code(tmp_path)))
        procs.append(
            subprocess.Popen(
                [*worker, "--name", "other"],
                env=other,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
                start_new_session=True,
            )
        )
        from distributed import Client

        with Client(address, timeout=30) as client:
            client.wait_for_workers(3, timeout=60)
        out = tmp_path / "out"
        run = subprocess.run(
            [*DIC, "study", str(path), "--out", str(out), "--cluster", address],
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert run.returncode == 0, run.stderr[-3000:]
        refusals = {line for line in run.stderr.splitlines() if "refused" in line}
        assert len(refusals) == 1 and "refused: it runs code" in refusals.pop(), run.stderr[-2000:]  # one worker
        local, remote = _rows(local_out / "results.csv"), _rows(out / "results.csv")
        assert [{c: r[c] for c in METRIC_COLUMNS} for r in remote] == [{c: r[c] for c in METRIC_COLUMNS} for r in local]
        assert len({r["worker"] for r in remote}) == 2  # both accepted workers ran points
    finally:
        # The workers first: a worker whose scheduler went before it may spend 15 s reconnecting before it ends.
        for p in reversed(procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(timeout=5)
