"""`dic experiment large-displacement`: the stiffness error of section 4 and its correction (eq. 41).

Forces of growing size along one task axis, each settled and released; the
effective stiffness F / dx along the axis is measured without and with the
orchestrator's incremental equilibrium update, and set beside eq. 39's
K_desired (J dtheta) / dx evaluated on the measured joint displacement, with
J taken where the orchestrator schedules it: at the measured (deflected)
posture, since rows are recomputed from the agents' angles.
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from coupler.task_space import task_to_wrench
from dicontrol.common.errors import ConfigError
from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.harness import launched, progress
from dicontrol.experiments.result import ExperimentResult
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot
from dicontrol.protocol.part_stats import plain

DISPLACEMENTS = (0.003, 0.01, 0.03, 0.06, 0.1)  # desired displacement along the axis [m] or [rad]
TORQUE_MARGIN = 0.9  # a load is run only if its static joint torques stay within this share of the limits


def static_torque_use(model: ArmModel, q: np.ndarray, wrench: np.ndarray) -> np.ndarray:
    """|J6^T w + G(q)| / torque limit per joint [-]: how much of each actuator a held wrench needs at q."""
    from dicontrol.model.mujoco_model import joint_torque_limits

    tau = model.jacobian6(q).T @ wrench + model.gravity(q)
    return np.abs(tau) / joint_torque_limits(model.spec)


def run_large_displacement(
    cfg: SystemConfig,
    out_dir: Path,
    axis: str = "x",
    displacements: tuple[float, ...] = DISPLACEMENTS,
    corrections: tuple[bool, ...] = (False, True),
) -> ExperimentResult:
    """Run each setting of ``corrections`` (without eq. 41, with it) on a freshly launched system, loading
    ``displacements`` in turn; write results.json and a PNG. A row made after the plant's safe stop (a joint
    past its velocity limit: the brakes hold the arm from then on) records it in ``safe_stop`` and is no
    stiffness; the progress and the summary say so."""
    spec = get_robot(cfg.robot)
    if axis not in spec.task:
        raise ConfigError(f"axis {axis!r} is not a task coordinate of {cfg.robot}; valid: {', '.join(spec.task)}")
    i = spec.task.index(axis)
    model = ArmModel(spec)
    if i not in model.task_space.loadable:
        raise ConfigError(f"axis {axis!r} is a joint angle of {cfg.robot}: no end-effector wrench loads it")
    k_des = cfg.stiffness[i]
    # Loads the actuators cannot hold would measure saturation, not stiffness: skip them, say so.
    skipped: list[dict[str, Any]] = []
    feasible = []
    for d in displacements:
        f = np.zeros(len(spec.task))
        f[i] = k_des * d
        use = static_torque_use(model, np.array(cfg.q0), task_to_wrench(spec.task, f))
        if use.max() > TORQUE_MARGIN:
            j = int(use.argmax())
            skipped.append({"displacement_target": d, "joint": j, "torque_share": float(use[j])})
            progress(
                f"large-displacement: skipping {d:g} along {axis}: joint {j} would need "
                f"{100 * use[j]:.0f} % of its torque limit"
            )
        else:
            feasible.append(d)
    if not feasible:
        raise ConfigError(f"no displacement of {list(displacements)} along {axis} is within the torque limits")
    displacements = tuple(feasible)
    rows: list[dict[str, Any]] = []
    codes: dict[str, dict[str, int]] = {}
    wall0 = time.monotonic()
    for correction in corrections:
        label = "with eq. 41 correction" if correction else "without correction"
        run_cfg = replace(cfg, stiffness_correction=correction)
        sub = out_dir / ("corrected" if correction else "uncorrected")
        with launched(run_cfg, sub, f"large-displacement on {cfg.robot}, {label}") as h:
            zero = np.zeros(3)
            base, _, _ = h.run.settle(np.zeros(len(spec.task)), displacements[0], 1e-3, min_s=1.0)
            q_base = np.array(h.run.wait_pair(0)[0].q)
            for d in displacements:
                f = np.zeros(len(spec.task))
                f[i] = k_des * d
                w = task_to_wrench(spec.task, f)
                h.client.set_wrench(w[:3], w[3:])
                pose, took, settled = h.run.settle(base, d, 1e-3, max_s=15.0)
                q_now = np.array(h.run.wait_pair(0)[0].q)
                dtheta = q_now - q_base
                dx = pose - base
                k_eff = f[i] / dx[i]
                k_eq39 = k_des * (model.task_jacobian(q_now) @ dtheta)[i] / dx[i]
                stop = plain(h.client.plant_stats().safe_stop)  # latched: every later row of this run is braked
                rows.append(
                    {
                        "correction": correction,
                        "displacement_target": d,
                        "force": f.tolist(),
                        "displacement": dx.tolist(),
                        "dtheta": dtheta.tolist(),
                        "K_eff": k_eff,
                        "K_eq39": k_eq39,
                        "error": k_eff / k_des - 1.0,
                        "settled": settled,
                        "settle_s": took,
                        "safe_stop": stop,
                    }
                )
                progress(
                    f"  {label}: F={f[i]:.3g} along {axis} -> d{axis}={dx[i] * 1e3:.3f}e-3, "
                    f"K_eff={k_eff:.1f} ({100 * (k_eff / k_des - 1):+.2f} %), eq. 39 gives {k_eq39:.1f}"
                    f"{'' if settled else ' (NOT settled)'}{_stopped(stop)}"
                )
                h.client.set_wrench(zero, zero)
                h.run.settle(base, d, 1e-2, min_s=0.2)
        codes["corrected" if correction else "uncorrected"] = h.exit_codes
    result = {
        "experiment": "large-displacement",
        "robot": cfg.robot,
        "axis": axis,
        "q0": list(cfg.q0),
        "K_desired": k_des,
        "rows": rows,
        "skipped": skipped,
        "exit_codes": codes,
        "wall_s": time.monotonic() - wall0,
        "config": cfg.to_dict(),
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "results.json").write_text(json.dumps(result, indent=2))
    from dicontrol.experiments.figures import plot_large_displacement

    plot_large_displacement(result, out_dir / "large_displacement.png")
    lines = [
        f"\nlarge displacement, {cfg.robot}, along {axis}, K_desired = {k_des:g}",
        f"  {'d target':>9s} {'K_eff uncorrected':>18s} {'eq. 39':>8s} {'K_eff corrected':>16s}",
    ]
    for d in displacements:
        un = next((r for r in rows if not r["correction"] and r["displacement_target"] == d), None)
        co = next((r for r in rows if r["correction"] and r["displacement_target"] == d), None)
        if un is not None and co is not None:
            lines.append(
                f"  {d:9.3f} {un['K_eff']:12.1f} ({100 * un['error']:+5.1f} %) {un['K_eq39']:8.1f} "
                f"{co['K_eff']:10.1f} ({100 * co['error']:+5.2f} %)"
                + ("  after a safe stop: braked, no stiffness" if un["safe_stop"] or co["safe_stop"] else "")
            )
    return ExperimentResult("large-displacement", result, True, tuple(lines))  # a sweep: it reports


def _stopped(stop: dict[str, Any] | None) -> str:
    """The progress line's note of the plant's safe stop ("" without one)."""
    if stop is None:
        return ""
    return (
        f" (after the plant's SAFE STOP at step {stop['step']}: joint {stop['joint']} at "
        f"{abs(stop['velocity_rad_s']):.2f} rad/s, beyond {stop['limit_rad_s']:g}; braked, no stiffness)"
    )


def row_note(row: dict[str, Any]) -> str:
    """What a row's K_eff is not: " (after a safe stop)" (a braked arm's), " (not settled)", or "" (a stiffness).
    Rows of results made before either was recorded count as settled, without a safe stop."""
    if row.get("safe_stop"):
        return " (after a safe stop)"
    return "" if row.get("settled", True) else " (not settled)"
