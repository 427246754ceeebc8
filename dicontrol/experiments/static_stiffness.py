"""`dic experiment static-stiffness`: the paper's figures 4 and 5 on the distributed system.

For each decoupler setting (on, then off) the arm is loaded at the end
effector with a set of task forces, one at a time and released in between;
each settled displacement from the unloaded pose is recorded, and the
effective Cartesian stiffness is fitted by least squares (slope of an affine
fit, so a small error in the unloaded pose does not bias it). With the
decoupler it should equal K_x; without it, the PD-only prediction
J^-T diag(Z_theta) J^-1.

Only the controlled task coordinates an end-effector wrench can load are
probed and fitted; a joint-angle extra coordinate (``q<i>`` on grla and panda)
and, under nullspace redundancy, the extra coordinate are left free. The
references are what the joint stiffness K_theta gives at the tip on those
coordinates, (J_L K^-1 J_L^T)^-1 with K = diag(K_theta) for the PD-only
prediction (coupler.impedance.tip_stiffness).
"""

from __future__ import annotations

import csv
import json
import logging
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np

from coupler.impedance import pd_only_cartesian_stiffness
from coupler.stiffness_fit import fit_stiffness, relative_error, scaled_compliance_error
from coupler.task_space import task_to_wrench
from dicontrol.bus.zenoh_bus import BusOptions
from dicontrol.common.errors import ConfigError
from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.harness import launched, progress
from dicontrol.experiments.result import ExperimentResult
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot
from orchestrator.gain_schedule import Desired, joint_gains

log = logging.getLogger("dic.experiment")

PROBE_DISPLACEMENT = 3e-3  # target displacement per probe along its axis [m] or [rad]
TOL_DECOUPLED = 0.01  # acceptance: ||K_eff - K_x|| / ||K_x||
TOL_PD_ONLY = 0.02  # acceptance: scaled compliance error from the PD-only prediction (see _results)


PROBE_MAGNITUDES = (1.0, -1.0, 0.5)


def probe_forces(
    stiffness: tuple[float, ...],
    displacement: float = PROBE_DISPLACEMENT,
    loaded: tuple[int, ...] | None = None,
    magnitudes: tuple[float, ...] = PROBE_MAGNITUDES,
) -> np.ndarray:
    """Task forces to apply, shape (N, m): each loaded axis at each of ``magnitudes`` (+1, -1, +0.5),
    then all of them at once.

    Each is scaled so that the desired stiffness gives ``displacement`` along its
    axis; axes not in ``loaded`` (default: all are) get no force.
    """
    k = np.asarray(stiffness, dtype=float)
    m = len(k)
    axes = tuple(range(m)) if loaded is None else loaded
    k = np.array([k[i] if i in axes else 0.0 for i in range(m)])
    probes = []
    for i in axes:
        for mag in magnitudes:
            f = np.zeros(m)
            f[i] = mag * k[i] * displacement
            probes.append(f)
    probes.append(-0.7 * k * displacement)
    return np.array(probes)


def probed_coordinates(
    cfg: SystemConfig, coordinates: tuple[str, ...] | None = None, model: ArmModel | None = None
) -> tuple[int, ...]:
    """Task indices the experiment loads and fits: controlled and loadable by an end-effector wrench.

    ``coordinates`` narrows them to those names (all by default); ConfigError names the valid ones
    if a requested coordinate cannot be probed.
    """
    spec = get_robot(cfg.robot)
    loadable = (model or ArmModel(spec)).task_space.loadable
    valid = tuple(i for i in cfg.controlled_task if i in loadable)
    if coordinates is None:
        return valid
    bad = [c for c in coordinates if c not in spec.task or spec.task.index(c) not in valid]
    if bad or not coordinates:
        raise ConfigError(
            f"cannot probe {bad or 'nothing'} on {cfg.robot} ({cfg.redundancy}); valid: "
            f"{', '.join(spec.task[i] for i in valid)}"
        )
    return tuple(i for i in valid if spec.task[i] in coordinates)


def run_static_stiffness(
    cfg: SystemConfig,
    out_dir: Path,
    displacement: float = PROBE_DISPLACEMENT,
    modes: tuple[bool, ...] = (True, False),
    coordinates: tuple[str, ...] | None = None,
    attach: BusOptions | None = None,
    magnitudes: tuple[float, ...] = PROBE_MAGNITUDES,
    in_process: bool | None = None,
) -> ExperimentResult:
    """Run the experiment on a freshly launched system; write results.json, samples.csv, PNG.

    ``coordinates`` probes and fits only those task coordinates (default: every one that can be);
    ``magnitudes`` are the probes of each, in units of the probe force (the tests use +1 and -1 only:
    still more probes than the fit has unknowns, with the all-at-once probe).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    result = measure_static_stiffness(cfg, out_dir, displacement, modes, coordinates, attach, magnitudes, in_process)
    _write(out_dir, cfg, result)
    return ExperimentResult("static-stiffness", result, bool(result["passed"]), tuple(summary_lines(result)))


def measure_static_stiffness(
    cfg: SystemConfig,
    out_dir: Path,
    displacement: float = PROBE_DISPLACEMENT,
    modes: tuple[bool, ...] = (True, False),
    coordinates: tuple[str, ...] | None = None,
    attach: BusOptions | None = None,
    magnitudes: tuple[float, ...] = PROBE_MAGNITUDES,
    in_process: bool | None = None,
) -> dict[str, Any]:
    """Load and fit for each decoupler setting of ``modes``, on a launched system (its log in ``out_dir``), the
    running arm at ``attach``, or ``in_process``; return results.json's fields, write nothing else."""
    spec = get_robot(cfg.robot)
    model = ArmModel(spec)
    q0 = np.array(cfg.q0)
    L = probed_coordinates(cfg, coordinates, model)
    J_L = model.task_jacobian(q0)[list(L)]
    K_theta, _ = joint_gains(model, Desired.from_config(cfg), q0)
    K_x = np.diag([cfg.stiffness[i] for i in L])
    K_pd = pd_only_cartesian_stiffness(J_L, K_theta)
    probes = probe_forces(cfg.stiffness, displacement, L, magnitudes)
    samples: list[dict[str, Any]] = []
    fits: dict[str, Any] = {}
    wall0 = time.monotonic()
    with launched(cfg, out_dir, f"static-stiffness on {cfg.robot}", attach, in_process) as h:
        client, run = h.client, h.run
        total = len(probes) * len(modes)
        done = 0
        for decoupler in modes:
            label = "with decoupler" if decoupler else "without decoupler"
            reply = client.set(decoupler=decoupler)
            run.wait_pair(int(reply["effective_k"]))
            zero = np.zeros(3)
            client.set_wrench(zero, zero)
            base, _, ok = run.settle(np.zeros(len(spec.task)), displacement, 1e-3, min_s=1.0)
            disp, forces = [], []
            for f in probes:
                w = task_to_wrench(spec.task, f)
                client.set_wrench(w[:3], w[3:])
                pose, took, settled = run.settle(base, displacement, 1e-3)
                client.set_wrench(zero, zero)
                d = pose - base
                disp.append(d[list(L)])
                forces.append(f[list(L)])
                done += 1
                samples.append(
                    {
                        "decoupler": decoupler,
                        "force": f[list(L)].tolist(),
                        "displacement": d[list(L)].tolist(),
                        "displacement_all": d.tolist(),
                        "settle_s": took,
                        "settled": settled,
                    }
                )
                progress(
                    f"[{done:2d}/{total}] {label}: F={np.round(f, 3).tolist()} -> "
                    f"dx={np.round(d * 1e3, 3).tolist()} (x1e-3) "
                    f"{'settled' if settled else 'NOT settled'} in {took:.2f} s sim"
                )
                run.settle(base, displacement, 1e-2, min_s=0.2)
            K_eff = fit_stiffness(np.array(disp), np.array(forces), intercept=True)
            ref = K_x if decoupler else K_pd
            fits["with_decoupler" if decoupler else "without_decoupler"] = {
                "K_eff": K_eff.tolist(),
                "error_vs_desired": relative_error(K_eff, K_x),
                "error_vs_pd_only_prediction": relative_error(K_eff, K_pd),
                "compliance_error_vs_pd_only_prediction": scaled_compliance_error(K_eff, K_pd, K_x),
                "error_vs_reference": relative_error(K_eff, ref),
                "reference": "desired" if decoupler else "pd_only_prediction",
                "baseline_settled": ok,
            }
    result = _results(cfg, K_x, K_pd, fits, samples, h.exit_codes, time.monotonic() - wall0, [spec.task[i] for i in L])
    result.update(h.stats_summary())
    return result


def _results(
    cfg: SystemConfig,
    K_x: np.ndarray,
    K_pd: np.ndarray,
    fits: dict[str, Any],
    samples: list[dict[str, Any]],
    codes: dict[str, int],
    wall_s: float,
    probed: list[str],
) -> dict[str, Any]:
    checks = []
    if "with_decoupler" in fits:
        checks.append(fits["with_decoupler"]["error_vs_desired"] < TOL_DECOUPLED)
    if "without_decoupler" in fits:
        # The PD-only stiffness can be badly conditioned (cond about 210 on panda): a stiffness fit
        # then amplifies sub-percent displacement errors along its stiff directions, so the prediction
        # is judged on what it predicts, the displacement per force (compliance), with each coordinate
        # scaled by its desired stiffness so that translations and rotations count alike.
        checks.append(fits["without_decoupler"]["compliance_error_vs_pd_only_prediction"] < TOL_PD_ONLY)
    return {
        "experiment": "static-stiffness",
        "robot": cfg.robot,
        "task": probed,
        "redundancy": cfg.redundancy,
        "task_all": list(get_robot(cfg.robot).task),
        "q0": list(cfg.q0),
        "K_desired": K_x.tolist(),
        "K_pd_only_prediction": K_pd.tolist(),
        **fits,
        "tolerances": {"with_decoupler_vs_desired": TOL_DECOUPLED, "without_decoupler_vs_pd_only": TOL_PD_ONLY},
        "passed": bool(checks) and all(checks) and all(s["settled"] for s in samples),
        "all_settled": all(s["settled"] for s in samples),
        "samples": samples,
        "exit_codes": codes,
        "wall_s": wall_s,
        "config": cfg.to_dict(),
    }


def _write(out_dir: Path, cfg: SystemConfig, result: dict[str, Any]) -> None:
    from dicontrol.experiments.figures import plot_force_displacement

    (out_dir / "results.json").write_text(json.dumps(result, indent=2))
    task = result["task"]
    with open(out_dir / "samples.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["decoupler", *[f"F_{c}" for c in task], *[f"d_{c}" for c in task], "settle_s", "settled"])
        for s in result["samples"]:
            w.writerow(
                [int(s["decoupler"]), *s["force"], *s["displacement"], f"{s['settle_s']:.3f}", int(s["settled"])]
            )
    plot_force_displacement(result, out_dir / "force_displacement.png")


def summary_lines(result: dict[str, Any]) -> list[str]:
    """What `dic experiment static-stiffness` prints of its results."""
    task = result["task"]
    lines = [
        f"\nstatic stiffness, {result['robot']} at q0={result['q0']} (task {', '.join(task)}; SI units)",
        f"  desired K_x diag:          {np.round(np.diag(result['K_desired']), 2).tolist()}",
    ]
    for key, label in (("with_decoupler", "with decoupler"), ("without_decoupler", "without decoupler")):
        if key in result:
            K = np.array(result[key]["K_eff"])
            lines += [
                f"  {label} K_eff:\n{_indent(K)}",
                f"    error vs desired {100 * result[key]['error_vs_desired']:.2f} %, vs PD-only prediction "
                f"{100 * result[key]['error_vs_pd_only_prediction']:.2f} % (compliance "
                f"{100 * result[key]['compliance_error_vs_pd_only_prediction']:.2f} %)",
            ]
    return [
        *lines,
        "  PD-only prediction (J diag(K_theta)^-1 J^T)^-1 (= J^-T diag(K_theta) J^-1 for a square J):",
        _indent(np.array(result["K_pd_only_prediction"])),
        f"  acceptance, this project's targets (stiffness <{100 * TOL_DECOUPLED:.0f} % from desired with the "
        f"decoupler, compliance <{100 * TOL_PD_ONLY:.0f} % from the PD-only prediction without; cond(K_pd) = "
        f"{np.linalg.cond(np.array(result['K_pd_only_prediction'])):.0f}): "
        f"{'PASS' if result['passed'] else 'FAIL'}",
    ]


def _indent(K: np.ndarray) -> str:
    return textwrap.indent(np.array2string(K, precision=2, suppress_small=True), "    ")
