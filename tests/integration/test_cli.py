"""The `dic` command line, run as a user would."""

import json
import subprocess
import sys

import numpy as np
import pytest

from dicontrol.launch.launcher import free_tcp_endpoint

DIC = [sys.executable, "-m", "dicontrol.cli.main"]


def dic(*args, timeout=120):
    return subprocess.run([*DIC, *args], capture_output=True, text=True, timeout=timeout)


def test_robots_json_lists_every_robot_with_its_model():
    """`dic robots --json` gives name, absolute model path, ee site, joints and task."""
    out = json.loads(dic("robots", "--json").stdout)
    names = {r["name"]: r for r in out["robots"]}
    assert names["planar3r"]["task"] == ["x", "z", "phi"] and names["planar3r"]["joints"] == 3
    assert names["planar2r"]["task"] == ["x", "z"] and names["planar2r"]["ee_site"] == "ee"
    assert names["grla"]["joints"] == 4 and names["grla"]["locked_joints"] == ["w1", "w2", "w3"]
    assert names["panda"]["task"] == ["x", "y", "z", "rx", "ry", "rz", "q2"] and names["panda"]["extra"] == "q2"
    for r in out["robots"]:
        assert r["model"].startswith("/") and r["model"].endswith(".xml")


@pytest.mark.parametrize(
    "args, message",
    [
        (["--robot", "planar2r", "--stiffness", "1,2,3"], "stiffness needs 2 values (x, z), got 3"),
        (["--robot", "puma"], "valid robots: grla, panda, planar2r, planar3r"),
        (["--robot", "planar3r", "--stiffness", "400,0,15"], "stiffness for z must be > 0"),
        (["--robot", "planar3r", "--impair", "angle:5->0:delay=1ms"], "names joint 5, which planar3r does not have"),
        (
            ["--robot", "planar3r", "--impair", "radio:delay=1ms"],
            "valid links: sense, cmd, angle, gains, wrench, state",
        ),
        (["--robot", "planar3r", "--impair", "cmd:loss=120%"], "loss must lie between 0 and 100 %"),
        (["--robot", "planar3r", "--mode", "warp"], "invalid choice: 'warp' (choose from 'lockstep', 'realtime')"),
    ],
)
def test_up_refuses_bad_values_with_a_clear_message(args, message):
    """Bad command-line values exit 2 with a message naming what is valid; nothing is started."""
    res = dic("up", *args, "--duration", "0.1")
    assert res.returncode == 2
    assert message in res.stderr


def test_experiments_refuse_options_they_would_ignore():
    """An option an experiment sets itself is refused with the reason, not silently dropped."""
    res = dic("experiment", "static-stiffness", "--robot", "planar2r", "--no-decoupler")
    assert res.returncode == 2 and "runs with and without the decoupler" in res.stderr
    res = dic("experiment", "decoupler-rate", "--robot", "planar2r", "--decoupler-rate", "200")
    assert res.returncode == 2 and "sweeps --rates" in res.stderr


@pytest.mark.integration
def test_up_runs_for_its_duration_and_exits_cleanly(tmp_path):
    """`dic up --duration` starts every part, runs, and shuts all down with exit code 0."""
    res = dic("up", "--robot", "planar2r", "--duration", "0.5", "--listen", free_tcp_endpoint())
    assert res.returncode == 0, res.stderr[-2000:]
    assert "plant finished: 500 steps" in res.stderr
    assert "INSECURE profile: any program on this bus can move a joint" in res.stderr  # the default says so


@pytest.mark.integration
def test_lockstep_runs_are_reproducible_bit_for_bit(tmp_path):
    """Two distributed runs starting away from equilibrium, and an in-process run, agree bit for bit."""
    traces = []
    for i in range(2):
        rec = tmp_path / f"run{i}.npy"
        res = dic(
            "up",
            "--robot",
            "planar3r",
            "--duration",
            "0.6",
            "--q-start",
            "0.6,-1.3,0.5",
            "--listen",
            free_tcp_endpoint(),
            "--record",
            str(rec),
        )
        assert res.returncode == 0, res.stderr[-2000:]
        traces.append(np.load(rec))
    a, b = traces
    assert a.shape == b.shape == (601, 10)
    assert np.ptp(a[:, 1:4], axis=0).max() > 0.02  # the arm really moved towards q0
    assert np.array_equal(a, b)
    # The same parts in one process, on the in-memory bus, give the same bits.
    from orchestrator.resolve import resolve_config

    assert np.array_equal(_in_process_trace(resolve_config("planar3r", q_start=(0.6, -1.3, 0.5)), 600), a)


@pytest.mark.integration
@pytest.mark.parametrize("lead", [None, 1])
def test_drive_split_lockstep_runs_are_bit_for_bit_the_in_process_run(tmp_path, lead):
    """--pd-loop drive over real processes: the drives in the plant, a drive command per decoupler period from
    each agent process over Zenoh (applying a period later, or with --drive-lead 1 the next step); the trace
    equals the in-process run's bit for bit, and each agent computed one command per period (61 in 0.6 s)."""
    rec, stats = tmp_path / "drive.npy", tmp_path / "stats.json"
    res = dic(
        "up",
        "--robot",
        "planar3r",
        "--duration",
        "0.6",
        "--q-start",
        "0.6,-1.3,0.5",
        "--pd-loop",
        "drive",
        *(() if lead is None else ("--drive-lead", str(lead))),
        "--listen",
        free_tcp_endpoint(),
        "--record",
        str(rec),
        "--stats-json",
        str(stats),
    )
    assert res.returncode == 0, res.stderr[-2000:]
    trace = np.load(rec)
    assert trace.shape == (601, 10) and np.ptp(trace[:, 1:4], axis=0).max() > 0.02
    from orchestrator.resolve import resolve_config

    cfg = resolve_config("planar3r", q_start=(0.6, -1.3, 0.5), pd_loop="drive", drive_lead_steps=lead)
    assert np.array_equal(_in_process_trace(cfg, 600), trace)
    final = json.loads(stats.read_text())
    assert final["plant"]["pd_loop"] == "drive" and final["plant"]["command_periods"] == [60, 60, 60]
    assert final["plant"]["late_commands"] == [0, 0, 0]
    assert [final[f"agent{i}"]["steps"] for i in range(3)] == [61, 61, 61]


def _in_process_trace(cfg, steps):
    """k, q, dq, tau at steps 0..steps of the in-process run, as `dic up --record` writes them."""
    from dicontrol.launch.in_process import InProcessSystem

    local = InProcessSystem(cfg)
    rows = []
    for k in range(steps + 1):
        q, dq, tau = local.sim.sense()
        rows.append(np.concatenate([[local.sim.k], q, dq, tau]))
        if k < steps:
            local.step()
    return np.array(rows)


@pytest.mark.integration
def test_impaired_lockstep_runs_are_reproducible_across_processes(tmp_path):
    """With delay, jitter and loss on the peer links and a delayed command link, the distributed run and the
    in-process run agree bit for bit (so the seeded impairments are the same in every process; two unimpaired
    distributed runs agree in the test above), differ from the unimpaired run, and the stats show the losses."""
    impair = ["--impair", "angle:delay=10ms,jitter=5ms,loss=5%", "--impair", "cmd:1:delay=2ms", "--seed", "4"]
    rec, stats = tmp_path / "run0.npy", tmp_path / "stats0.json"
    res = dic(
        "up",
        "--robot",
        "planar3r",
        "--duration",
        "0.4",
        "--q-start",
        "0.6,-1.3,0.5",
        "--listen",
        free_tcp_endpoint(),
        "--record",
        str(rec),
        "--stats-json",
        str(stats),
        *impair,
    )
    assert res.returncode == 0, res.stderr[-2000:]
    traces = [np.load(rec)]
    final = json.loads((tmp_path / "stats0.json").read_text())
    assert final["plant"]["steps"] == 400 and final["plant"]["late_commands"] == [0, 400, 0]
    links = final["agent0"]["links"]
    assert set(links) == {"angle/1/0", "angle/2/0"} and all(c["dropped"] > 0 for c in links.values())
    assert "link angle/1/0" in res.stderr  # the run summary names what the links did
    from dicontrol.config.impairments import parse_rule
    from dicontrol.launch.in_process import InProcessSystem
    from orchestrator.resolve import resolve_config

    cfg = resolve_config(
        "planar3r",
        q_start=(0.6, -1.3, 0.5),
        seed=4,
        impairments=(
            parse_rule("angle:delay=10ms,jitter=5ms,loss=5%").to_dict(),
            parse_rule("cmd:1:delay=2ms").to_dict(),
        ),
    )
    assert np.array_equal(_in_process_trace(cfg, 400), traces[0])
    clean = InProcessSystem(resolve_config("planar3r", q_start=(0.6, -1.3, 0.5)))
    clean.run(400)
    assert not np.array_equal(clean.sim.sense()[0], traces[0][-1, 1:4])
