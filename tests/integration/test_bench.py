"""`dic bench` on the real processes: the hop breakdown of a step, and a sweep with its table and figure."""

import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.integration


def _dic(*args, timeout=240):
    res = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", *args], capture_output=True, text=True, timeout=timeout
    )
    assert res.returncode == 0, res.stderr[-3000:]
    return res


def test_bench_times_each_hop_of_a_step(tmp_path):
    """Every part traced every step; the hops come in causal order and fit inside one step."""
    out = tmp_path / "bench.json"
    res = _dic("bench", "--robot", "chain3", "--steps", "400", "--hops", "--json", str(out))
    result = json.loads(out.read_text())
    assert result["steps"] == 400 and result["joints"] == 3
    assert result["zenoh_runtime"]  # the plant says which Zenoh runtime it ran on
    h = result["hops"]
    assert h["steps"] >= 300 and len(h["agents"]) == 3
    for a in h["agents"]:
        assert 0 < a["wake_us"] < h["last_command_out_us"] and a["compute_us"] > 0
    assert 0 < h["publish_us"] < h["step_us"]
    assert h["first_agent_wake_us"] <= min(a["wake_us"] for a in h["agents"]) + 1e-6
    assert h["plant_wakes_per_step"] >= 1
    assert "agent  woken at" in res.stderr


def test_sweep_alternates_runs_and_writes_table_and_figure(tmp_path):
    """A sweep alternates the systems' runs and writes a summary of each system, a table and a figure."""
    out = tmp_path / "sweep"
    res = _dic(
        "bench", "--sweep", "--systems", "chain2,planar2r", "--repeats", "2", "--steps", "200", "--out", str(out)
    )
    report = json.loads((out / "sweep.json").read_text())
    assert [r["robot"] for r in report["runs"]] == ["chain2", "planar2r", "chain2", "planar2r"]
    for row in report["summary"]:
        assert row["runs"] == 2
        s = row["steps_per_s"]
        assert s["min"] <= s["median"] <= s["max"] and s["min"] > 0
        assert row["local_steps_per_s"]["median"] > 0
    assert (out / "sweep.png").stat().st_size > 10_000
    assert "| chain2 | 2 |" in res.stdout and "| planar2r | 2 |" in res.stdout


def test_sweep_refuses_flags_of_one_robot(tmp_path):
    """A sweep refuses a flag that belongs to one robot, naming it."""
    res = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "bench", "--sweep", "--stiffness", "1,2", "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode != 0 and "--stiffness belongs to one robot" in res.stderr


def test_bench_floor_runs_the_bare_loop_of_the_same_shape_beside_it(tmp_path):
    """--floor: the bare Zenoh loop (one process putting to N that answer) runs in the same invocation; the
    ratio is in the JSON, and the floor outruns the arm (it has no control law, no physics); --floor refuses
    the drive split, which it does not model."""
    out = tmp_path / "bench.json"
    res = _dic("bench", "--robot", "planar2r", "--steps", "400", "--floor", "--json", str(out))
    result = json.loads(out.read_text())
    assert result["joints"] == 2 and result["floor_steps_per_s"] > result["steps_per_s"] > 0
    assert result["floor_over_steps"] == pytest.approx(result["floor_steps_per_s"] / result["steps_per_s"])
    assert "against the bare loop's" in res.stderr
    bad = subprocess.run(
        [sys.executable, "-m", "dicontrol.cli.main", "bench", "--robot", "planar2r", "--floor", "--pd-loop", "drive"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert bad.returncode != 0 and "--floor compares" in bad.stderr


def test_the_cost_curve_runs_its_default_path_at_a_reduced_size(tmp_path):
    """`dic bench --cost-curve` on a chain of 3 joints, 0.5 s in real time and 100 lockstep steps: exit 0, a table
    with the point, its CPU per period and the floor's, and the files (the fit, which needs two points, is tested
    on its own: tests/bench/test_cost_curve.py)."""
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "bench",
            "--cost-curve",
            "--joints",
            "3",
            "--seconds",
            "0.5",
            "--steps",
            "100",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    report = json.loads((tmp_path / "cost.json").read_text())
    assert [p["joints"] for p in report["points"]] == [3]
    for p in report["points"]:
        assert p["agent_cpu_ms_per_period"] > 0 and p["floor_cpu_ms_per_period"] > 0 and p["lockstep_steps_per_s"] > 0
        assert p["floor_angles_per_period"] == pytest.approx(p["joints"] - 1, rel=0.05)
    assert report["fits"] == {} and "| 3 | 3 |" in res.stdout
    assert (tmp_path / "cost.png").stat().st_size > 0 and (tmp_path / "cost.md").exists()
