"""Contact on the distributed system: real processes, a real router, real MuJoCo (planar3r's experiment; panda
pressed, moved to poses and pushed; an unstable contact stopped)."""

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from dicontrol.config.impairments import parse_rule
from dicontrol.experiments.contact import FORCE_TOLERANCE, default_surface, predictions, pressed_surface
from dicontrol.experiments.harness import launched
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.mujoco_model import model_facts
from dicontrol.model.robots import get_robot
from orchestrator.posture import solve_pose
from orchestrator.resolve import resolve_config


@pytest.mark.integration
def test_contact_experiment_on_planar3r(tmp_path):
    """`dic experiment contact`: the force with and without the decoupler and the contact's delay margin, each
    beside its theory; the torque sensors' estimate equal to the plant's ground truth."""
    out = tmp_path / "contact"
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "experiment",
            "contact",
            "--robot",
            "planar3r",
            "--pd-loop",
            "drive",
            "--approach",
            "0.5",
            "--max-delay",
            "0.06",
            "--out",
            str(out),
            "--in-process",
        ],  # the experiment's logic; test_pose_target_... presses over processes
        capture_output=True,
        text=True,
        timeout=300,
    )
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
def test_pose_target_contact_force_and_wrench_estimate(tmp_path):
    """panda with a soft block under its tip: `dic set --pose` moves it along a path of two poses (and an
    unreachable one is refused with the reason); a pose 5 mm into the block presses it with the force
    K_x k_w / (K_x + k_w) depth; the orchestrator's estimate from the joints' torque sensors is that force,
    and a wrench applied at the tip."""
    cfg = resolve_config("panda", pd_loop="drive", estimate_rate_hz=100.0)  # every decoupler period
    cfg = replace(cfg, environment=(default_surface(cfg),))
    arm = ArmModel(get_robot("panda"))
    start = arm.ee_position(np.array(cfg.q0))
    target = start + np.array([0.03, -0.02, 0.04])  # up and away from the block, 5 mm under the tip at q0
    with launched(cfg, tmp_path, "pose, contact and estimate", paced=False) as h:  # `dic set` drives it too
        endpoint = h.system.endpoint
        cli = [sys.executable, "-m", "dicontrol.cli.main", "set", "--connect", endpoint]
        via = (start + target) / 2
        done = subprocess.run(
            [
                *cli,
                "--json",
                "--pose",
                ",".join(f"{v:.6f}" for v in via),
                "--pose",
                ",".join(f"{v:.6f}" for v in target),
                "--every",
                "0.5",
            ],
            capture_output=True,
            text=True,
            timeout=60,
        )  # a path of two poses
        assert done.returncode == 0, done.stderr
        replies = [json.loads(line) for line in done.stdout.splitlines()]
        assert np.allclose([r["pose"] for r in replies], [via, target], atol=1e-6)
        assert all(len(r["q0"]) == 7 for r in replies) and replies[1]["effective_k"] > replies[0]["effective_k"]
        k = h.run.wait_pair(0)[0].k
        pair = h.run.wait_pair(k + 1500)  # the set filter's time constant is 0.2 s
        assert np.allclose(pair[1].pos, target, atol=5e-4), (pair[1].pos, target)
        refused = subprocess.run([*cli, "--pose", "3,0,0.4"], capture_output=True, text=True, timeout=60)
        assert refused.returncode != 0 and "out of reach" in refused.stderr, refused.stderr
        # Into the block: its face is 5 mm under the tip sphere at q0; the sphere's centre to 5 mm beyond the
        # posture at which it touches (penetration counts from the sphere's surface).
        surface = pressed_surface(cfg)
        touch = start - np.array([0.0, 0.0, 0.005])
        q_touch = solve_pose(arm, tuple(touch.tolist()), np.array(cfg.q0), model_facts(arm.spec).joint_limits)
        h.client.set(pose=(touch - np.array([0.0, 0.0, 0.005])).tolist())
        k = h.run.wait_pair(0)[0].k
        h.run.wait_pair(k + 2500)
        normal = np.array(surface.normal_vector())
        pressed = [float(np.dot(c.force, normal)) for c in h.client.contacts_since(k + 2000)]
        felt = [float(np.dot(e.force, normal)) for e in h.client.estimates_since(k + 2000)]
        theory = predictions(cfg, surface, 0.005, q_touch)["decoupler"]["force_n"]
        assert np.mean(pressed) == pytest.approx(theory, rel=0.01), (np.mean(pressed), theory)
        assert np.mean(felt) == pytest.approx(np.mean(pressed), abs=0.01)
        h.client.set(pose=target.tolist())  # off the block again, and at rest there
        h.run.wait_pair(h.run.wait_pair(0)[0].k + 1500)
        force, torque = np.array([5.0, -4.0, 6.0]), np.array([0.0, 0.3, 0.0])
        h.client.set_wrench(force, torque)
        k = h.run.wait_pair(0)[0].k
        h.run.wait_pair(k + 2000)  # at rest again: in motion the estimate carries the links' inertial torques
        est = h.client.estimates_since(k + 1500)
        assert len(est) > 20  # every decoupler period
        assert not any(c.contacts for c in h.client.contacts_since(k + 1500))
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
            stop = h.client.plant_stats().safe_stop
            if stop is not None:
                break
        assert stop is not None, "the contact did not go unstable within 10 s"
        at = h.run.wait_pair(k + 500)
        assert np.max(np.abs(at[0].dq)) < 0.05, at[0].dq  # braked to rest
        assert not h.system.exited()
    assert all(c == 0 for c in h.exit_codes.values()), h.exit_codes
