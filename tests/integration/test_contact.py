"""Contact on the distributed system: real processes, a real router, real MuJoCo."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from dicontrol.common.arm_model import ArmModel
from dicontrol.common.impairments import parse_rule
from dicontrol.common.robots import get_robot
from dicontrol.experiments.contact import FORCE_TOLERANCE, default_surface, run_contact
from dicontrol.experiments.harness import launched
from orchestrator.resolve import resolve_config


@pytest.mark.integration
def test_contact_experiment_on_planar3r(tmp_path):
    """`dic experiment contact`: the force with and without the decoupler and the contact's delay margin, each
    beside its theory; the torque sensors' estimate equal to the plant's ground truth."""
    out = tmp_path / "contact"
    run = subprocess.run([sys.executable, "-m", "dicontrol.cli.main", "experiment", "contact", "--robot", "planar3r",
                          "--pd-loop", "drive", "--out", str(out)], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr[-3000:]
    result = json.loads((out / "results.json").read_text())
    for phase in ("decoupler", "pd_only"):
        r = result[phase]
        assert abs(r["relative_error"]) < FORCE_TOLERANCE, r
        assert r["force_measured_n"] > 1.0
        assert abs(r["estimate_error_n"]) < 0.01 * r["force_measured_n"], r
    # the PD loops alone press harder here: the decoupler is what makes the force K_x's
    assert result["pd_only"]["force_measured_n"] > 2 * result["decoupler"]["force_measured_n"]
    assert result["decoupler"]["bounces"] == 0
    pred, meas = result["contact_margin_predicted_s"], result["contact_margin_measured_s"]
    assert pred is not None and meas is not None and abs(meas - pred) <= 0.1 * pred, result["margins"]
    assert (out / "contact.png").stat().st_size > 10_000 and (out / "margin_angle.png").exists()


@pytest.mark.integration
def test_contact_force_on_panda(tmp_path):
    """panda pressed into a block below its tip: the force K_x k_w / (K_x + k_w) depth, and the PD-only one."""
    result = run_contact(resolve_config("panda", pd_loop="drive"), tmp_path, margins=False, window_s=2.0)
    assert result["passed"], result
    assert abs(result["decoupler"]["relative_error"]) < 0.01
    assert abs(result["pd_only"]["relative_error"]) < 0.01


@pytest.mark.integration
def test_pose_target_and_wrench_estimate(tmp_path):
    """panda: `dic set --pose` reaches the pose (and an unreachable one is refused with the reason); a wrench
    applied at the tip is what the orchestrator estimates from the joints' torque sensors."""
    cfg = resolve_config("panda", pd_loop="drive", estimate_rate_hz=100.0)  # every decoupler period
    arm = ArmModel(get_robot("panda"))
    start = arm.ee_position(np.array(cfg.q0))
    target = start + np.array([0.03, -0.02, 0.04])
    with launched(cfg, tmp_path, "pose and estimate") as h:
        endpoint = h.system.endpoint
        cli = [sys.executable, "-m", "dicontrol.cli.main", "set", "--connect", endpoint]
        via = (start + target) / 2
        done = subprocess.run([*cli, "--pose", ",".join(f"{v:.6f}" for v in via), "--pose",
                               ",".join(f"{v:.6f}" for v in target), "--every", "0.5"],
                              capture_output=True, text=True, timeout=60)  # a path of two poses
        assert done.returncode == 0, done.stderr
        replies = [json.loads(line) for line in done.stdout.splitlines()]
        assert np.allclose([r["pose"] for r in replies], [via, target], atol=1e-6)
        assert all(len(r["q0"]) == 7 for r in replies) and replies[1]["effective_k"] > replies[0]["effective_k"]
        k = h.run.wait_pair(0)[0].k
        pair = h.run.wait_pair(k + 1500)  # the set filter's time constant is 0.2 s
        assert np.allclose(pair[1].pos, target, atol=5e-4), (pair[1].pos, target)
        refused = subprocess.run([*cli, "--pose", "3,0,0.4"], capture_output=True, text=True, timeout=60)
        assert refused.returncode != 0 and "out of reach" in refused.stderr, refused.stderr
        force, torque = np.array([5.0, -4.0, 6.0]), np.array([0.0, 0.3, 0.0])
        h.client.set_wrench(force, torque)
        k = h.run.wait_pair(0)[0].k
        h.run.wait_pair(k + 2000)  # at rest again: in motion the estimate carries the links' inertial torques
        est = h.client.estimates_since(k + 1500)
        assert len(est) > 20  # every decoupler period
        f = np.mean([e.force for e in est], axis=0)
        tq = np.mean([e.torque for e in est], axis=0)
        assert np.allclose(f, force, atol=0.02 * np.linalg.norm(force)), f
        assert np.allclose(tq, torque, atol=0.02), tq


@pytest.mark.integration
def test_unstable_contact_is_stopped_safely(tmp_path):
    """planar3r pressed into a block with 80 ms on every angle link (its contact margin is 31 ms): the contact
    goes unstable, the plant's velocity limit stops the arm with its brakes, and every part stays up."""
    cfg = resolve_config("planar3r", pd_loop="drive")
    cfg = replace(cfg, environment=(default_surface(cfg),), impairments=(parse_rule("angle:delay=80ms").to_dict(),))
    tip = ArmModel(get_robot("planar3r")).ee_position(np.array(cfg.q0))
    with launched(cfg, tmp_path, "unstable contact") as h:
        h.client.set(pose=[tip[0] + 0.015, tip[1], tip[2]])  # 5 mm gap, 10 mm behind the surface
        k = h.run.wait_pair(0)[0].k
        stop = None
        for _ in range(40):
            k = h.run.wait_pair(k + 250)[0].k
            stop = h.client.stats("plant")["safe_stop"]
            if stop is not None:
                break
        assert stop is not None, "the contact did not go unstable within 10 s"
        at = h.run.wait_pair(k + 500)
        assert np.max(np.abs(at[0].dq)) < 0.05, at[0].dq  # braked to rest
        assert not h.system.exited()
    assert all(c == 0 for c in h.exit_codes.values()), h.exit_codes
