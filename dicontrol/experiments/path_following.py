"""`dic experiment path`: gain scheduling along a motion (line or circle).

The orchestrator moves the equilibrium along the path and reschedules the
rows as the posture changes (50 Hz here). Four runs of one configuration:
with and without the decoupler, each unloaded and with a constant probe force
along x. Lockstep makes the runs comparable step by step, so the stiffness
along the path is F / (x_loaded - x_unloaded) at every recorded step, set
beside the prediction (K_x with the decoupler, J^-T diag(Z_theta) J^-1 of the
posture without). The unloaded run with the decoupler gives the tracking error.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from coupler.impedance import joint_impedance, pd_only_cartesian_stiffness
from coupler.path import SHAPES, path_offset
from coupler.task_space import task_to_wrench
from dicontrol.common.errors import ConfigError
from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.harness import launched, progress, run_task_space
from dicontrol.experiments.result import ExperimentResult
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot
from orchestrator.resolve import check_path_reachable

PROBE_DISPLACEMENT = 3e-3


def _record(cfg: SystemConfig, out_dir: Path, label: str, force: np.ndarray | None) -> dict[int, tuple[Any, Any]]:
    spec = get_robot(cfg.robot)
    end_k = round((cfg.path_start_s + cfg.path_period_s + 0.5) / cfg.dt)
    with launched(cfg, out_dir, label) as h:
        if force is not None:
            w = task_to_wrench(spec.task, force)
            h.client.set_wrench(w[:3], w[3:])
        last = 0
        while last < end_k:
            h.run.check()
            last = h.run.wait_pair(last + 1)[0].k
        pairs = {p[0].k: p for p in h.client.pairs_since(0)}
    if any(h.exit_codes.values()):
        raise ConfigError(f"{label}: parts failed: {h.exit_codes}")
    return pairs


def run_path(cfg: SystemConfig, out_dir: Path, shape: str = SHAPES[0]) -> ExperimentResult:
    """Run the four runs; write results.json and path.png; return the results."""
    if shape not in SHAPES:
        raise ConfigError(f"unknown path shape {shape!r}; valid: {', '.join(SHAPES)}")
    spec = get_robot(cfg.robot)
    cfg = replace(cfg, path=shape, schedule_rate_hz=50.0)
    check_path_reachable(cfg)
    model = ArmModel(spec)
    force = np.zeros(len(spec.task))
    force[0] = cfg.stiffness[0] * PROBE_DISPLACEMENT
    runs: dict[tuple[bool, bool], dict[int, tuple[Any, Any]]] = {}
    wall0 = time.monotonic()
    for decoupler in (True, False):
        for loaded in (False, True):
            name = f"{'with' if decoupler else 'without'} decoupler, {'loaded' if loaded else 'unloaded'}"
            sub = out_dir / f"{'dec' if decoupler else 'pd'}-{'loaded' if loaded else 'free'}"
            runs[(decoupler, loaded)] = _record(
                replace(cfg, decoupler=decoupler),
                sub,
                f"path ({shape}) on {cfg.robot}, {name}",
                force if loaded else None,
            )
    x0 = model.task_pose(np.array(cfg.q0))
    task_space = run_task_space(cfg)  # positions as the model's; rotations from the orientation at q0
    t0, t1 = cfg.path_start_s, cfg.path_start_s + cfg.path_period_s
    steps = sorted(k for k in runs[(True, False)] if t0 <= k * cfg.dt <= t1 and all(k in r for r in runs.values()))
    t = np.array([k * cfg.dt for k in steps])

    def poses(key: tuple[bool, bool]) -> np.ndarray:
        return np.array(
            [
                task_space.values_from_quat(
                    np.array(runs[key][k][1].pos), np.array(runs[key][k][1].quat), np.array(runs[key][k][0].q)
                )
                for k in steps
            ]
        )

    desired = np.array([x0[:2] + path_offset(shape, tk, cfg.path_amplitude_m, cfg.path_period_s, t0) for tk in t])
    free_on, load_on, free_pd, load_pd = (
        poses(k) for k in ((True, False), (True, True), (False, False), (False, True))
    )
    err = np.linalg.norm(free_on[:, :2] - desired, axis=1)
    k_on = force[0] / (load_on[:, 0] - free_on[:, 0])
    k_pd = force[0] / (load_pd[:, 0] - free_pd[:, 0])
    k_pred = []
    for k in steps:
        q = np.array(runs[(False, False)][k][0].q)
        J = model.task_jacobian(q)
        K_pd = pd_only_cartesian_stiffness(J, joint_impedance(J, np.diag(cfg.stiffness), np.diag(cfg.damping))[0])
        k_pred.append(force[0] / np.linalg.solve(K_pd, force)[0])
    k_pred_arr = np.array(k_pred)
    kx = cfg.stiffness[0]
    result: dict[str, Any] = {
        "experiment": "path",
        "robot": cfg.robot,
        "shape": shape,
        "amplitude_m": cfg.path_amplitude_m,
        "period_s": cfg.path_period_s,
        "schedule_rate_hz": cfg.schedule_rate_hz,
        "probe_force": force.tolist(),
        "feedforward": cfg.path_feedforward,
        "tracking_rms_m": float(np.sqrt(np.mean(err**2))),
        "tracking_max_m": float(err.max()),
        "with_decoupler_K_x_rel_error": {
            "mean": float(np.mean(np.abs(k_on / kx - 1))),
            "max": float(np.max(np.abs(k_on / kx - 1))),
        },
        "without_decoupler_vs_prediction_rel_error": {
            "mean": float(np.mean(np.abs(k_pd / k_pred_arr - 1))),
            "max": float(np.max(np.abs(k_pd / k_pred_arr - 1))),
        },
        "without_decoupler_K_x_range": [float(k_pd.min()), float(k_pd.max())],
        "samples": len(steps),
        "wall_s": time.monotonic() - wall0,
        "config": cfg.to_dict(),
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "results.json").write_text(json.dumps(result, indent=2))
    from dicontrol.experiments.figures import plot_path

    plot_path(result, t, desired, free_on, err, k_on / kx, k_pd / kx, k_pred_arr / kx, spec.task, out_dir / "path.png")
    progress("")
    e = result["with_decoupler_K_x_rel_error"]
    p = result["without_decoupler_vs_prediction_rel_error"]
    lo, hi = result["without_decoupler_K_x_range"]
    lines = (
        f"path ({shape}, {cfg.path_amplitude_m * 100:g} cm, {cfg.path_period_s:g} s) on {cfg.robot}, "
        f"rescheduled at {cfg.schedule_rate_hz:g} Hz, "
        f"velocity feed-forward {'on' if cfg.path_feedforward else 'off'}",
        f"  tracking error (with decoupler): RMS {result['tracking_rms_m'] * 1e3:.2f} mm, "
        f"max {result['tracking_max_m'] * 1e3:.2f} mm",
        f"  K_x along the path with decoupler: mean |error| {100 * e['mean']:.2f} %, max {100 * e['max']:.2f} %",
        f"  without decoupler: K_x from {lo:.0f} to {hi:.0f} N/m along the path; against the PD-only "
        f"prediction mean |error| {100 * p['mean']:.2f} %, max {100 * p['max']:.2f} %",
    )
    return ExperimentResult("path", result, True, lines)  # it reports; the tests and the docs judge
