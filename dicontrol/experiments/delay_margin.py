"""`dic experiment delay-margin`: how much delay a link class tolerates, measured beside the theory.

For each delay d (whole control steps: lockstep delays are counted in steps) the
real parts run in one process on the in-memory bus with the delay on every link of
the class (``angle``: all peer links; ``local``: each joint's own sense and cmd
links, i.e. its PD and torque loops made remote), starting from a small offset of
every joint from q0. The growth rate of the oscillation is fitted to the envelope
of |q - q0|; a run whose arm leaves 0.3 rad, drives an actuator to its torque
limit, or still swings at more than twice its start offset in its last second
(a limit cycle) counts as unstable too; the measured margin is the smallest delay
at which it grows. The
prediction is the same loop linearized at q0 (coupler/delay_margin.py): the
smallest delay whose monodromy spectral radius reaches 1.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from coupler.delay_margin import LinearArm, Loop
from coupler.loop_stability import growth_rate_per_s, spectral_radius
from dicontrol.common.errors import ConfigError
from dicontrol.config.command_defaults import MARGIN_RUN_S as RUN_S
from dicontrol.config.command_defaults import MAX_DELAY_S
from dicontrol.config.impairments import parse_rule
from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.harness import progress
from dicontrol.experiments.result import ExperimentResult
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.mujoco_model import load_mujoco_model
from dicontrol.model.robots import get_robot
from orchestrator.gain_schedule import Desired, joint_gains

LINKS = ("angle", "local")
OFFSET_RAD = 0.02  # start offset of every joint from q0: torques well above friction, small for linearity
WINDOW_S = 0.1  # envelope window
SKIP_S = 0.5  # transient of the impedance itself, not fitted
DIVERGED_RAD = 0.3  # |q - q0| beyond which the run is stopped: unstable
GROWTH_THRESHOLD = 0.01  # [1/s] fitted growth above which a run counts as unstable (stable runs near a
# margin fit about -0.02/s, growing ones track the predicted growth: grla, 0.014 against 0.030 at 243 ms)
GREW_FACTOR = 2.0  # over the last second, |q - q0| above this many times the start offset: it grew
MARGIN_TOLERANCE = 0.10  # acceptance: the measured onset within 10 % of the prediction
SATURATED = 0.95  # share of an actuator's torque limit: a loop that drives an actuator there is unstable,
# even when a heavy arm barely moves (a torque loop oscillating against its limits)


def linear_arm(cfg: SystemConfig) -> LinearArm:
    """The plant's model at rest at q0, read from the MuJoCo model the plant runs."""
    model = load_mujoco_model(get_robot(cfg.robot))
    data = mujoco.MjData(model)
    q0 = np.array(cfg.q0, dtype=float)

    def gravity(q: np.ndarray) -> np.ndarray:
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        return data.qfrc_bias.copy()

    gravity(q0)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    h = 1e-6
    G = np.column_stack([(gravity(q0 + h * e) - gravity(q0 - h * e)) / (2 * h) for e in np.eye(model.nv)])
    lags = np.array(model.actuator_dynprm[:, 0])
    if not np.allclose(lags, lags[0]):
        raise ConfigError(f"{cfg.robot}: the delay-margin model takes one actuator lag for all joints, got {lags}")
    return LinearArm(M, G, np.array(model.dof_damping), float(lags[0]))


def loop_for(cfg: SystemConfig, K: np.ndarray, B: np.ndarray, link: str, delay_steps: int) -> Loop:
    """The linear loop of ``cfg`` with ``delay_steps`` on every link of class ``link`` (angle or local)."""
    local = link != "angle"
    return loop_with_delays(
        cfg,
        K,
        B,
        angle_steps=0 if local else delay_steps,
        sense_steps=delay_steps if local else 0,
        cmd_steps=delay_steps if local else 0,
    )


def loop_with_delays(
    cfg: SystemConfig, K: np.ndarray, B: np.ndarray, angle_steps: int, sense_steps: int, cmd_steps: int
) -> Loop:
    """The linear loop of ``cfg`` (joint gains K, B [N m/rad], [N m s/rad], shape (n, n)) with these delays
    [control steps] on every angle, sensing and command link."""
    return Loop(
        K,
        B,
        cfg.decoupler,
        cfg.dt,
        cfg.decoupler_period_steps,
        cfg.peer_latency_steps,
        angle_delay=angle_steps,
        sense_delay=sense_steps,
        cmd_delay=cmd_steps,
        torque_kp=cfg.torque_kp,
        torque_ki_per_s=cfg.torque_ki_per_s,
        peer_hold=cfg.peer_hold,
        physics_substeps=cfg.substeps,
        pd_loop=cfg.pd_loop,
        drive_lead=cfg.drive_lead,
    )


def check_linear_model(cfg: SystemConfig) -> None:
    """ConfigError unless the delay-margin model holds ``cfg``: the plain impedance at rest, a zero or first-order
    peer hold (what coupler/delay_margin.py models)."""
    if cfg.peer_hold not in ("zero", "first"):
        raise ConfigError(f"--peer-hold {cfg.peer_hold} has no linear model in the theory yet; valid: zero, first")
    if cfg.inertia is not None or cfg.redundancy != "augmented" or cfg.path is not None:
        raise ConfigError("delay-margin models the plain impedance at rest: no --inertia, --redundancy or path")


def check_delay_margin(cfg: SystemConfig, link: str) -> None:
    """ConfigError naming what `dic experiment delay-margin --link LINK` cannot run for ``cfg``."""
    if link not in LINKS:
        raise ConfigError(f"--link {link!r} is not a link class; valid: {', '.join(LINKS)}")
    check_linear_model(cfg)
    if cfg.impairments:
        raise ConfigError("delay-margin sets the delays itself: give no --impair")


def impairments_for(link: str, delay_steps: int, dt: float) -> tuple[dict[str, Any], ...]:
    ms = f"{delay_steps * dt * 1e3:g}ms"
    specs = [f"angle:delay={ms}"] if link == "angle" else [f"sense:delay={ms}", f"cmd:delay={ms}"]
    return tuple(parse_rule(s).to_dict() for s in specs) if delay_steps > 0 else ()


def fitted_growth(t: np.ndarray, amplitude: np.ndarray) -> float:
    """Growth rate [1/s] of the envelope (peak of ``amplitude`` per window) after the transient."""
    edges = np.arange(SKIP_S, t[-1] + 1e-9, WINDOW_S)
    centers, peaks = [], []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sel = (t >= a) & (t < b)
        if sel.any():
            centers.append((a + b) / 2)
            peaks.append(max(float(amplitude[sel].max()), 1e-12))
    if len(peaks) < 3:
        return float("inf") if amplitude[-1] > DIVERGED_RAD else 0.0
    slope, _ = np.polyfit(np.array(centers), np.log(np.array(peaks)), 1)
    return float(slope)


def measure(
    cfg: SystemConfig,
    link: str,
    delay_steps: int,
    run_s: float = RUN_S,
    rest: np.ndarray | None = None,
    start: np.ndarray | None = None,
) -> dict[str, Any]:
    """One in-process lockstep run with ``delay_steps`` on ``link``: its fitted growth rate [1/s].

    The arm starts at ``start`` [rad] (default: every joint OFFSET_RAD from q0) and its motion is measured
    from ``rest`` [rad] (default q0), the posture it rests at when the loop is stable.
    """
    from dicontrol.launch.in_process import InProcessSystem

    q0 = np.array(cfg.q0) if rest is None else np.asarray(rest, dtype=float)
    q_start = q0 + OFFSET_RAD if start is None else np.asarray(start, dtype=float)
    offset = float(np.max(np.abs(q_start - q0)))
    # The plant's safe stop is off: this measures the loop itself, and a brake that trips on the
    # velocity limit would hide the very growth it measures.
    run_cfg = replace(
        cfg,
        q_start=tuple(q_start.tolist()),
        impairments=impairments_for(link, delay_steps, cfg.dt),
        velocity_limit_scale=None,
    )
    system = InProcessSystem(run_cfg)
    steps = round(run_s / cfg.dt)
    amp = np.zeros(steps)
    diverged = saturated = False
    limits = system.sim.torque_limits
    for k in range(steps):
        system.step()
        data = system.sim.data
        amp[k] = float(np.max(np.abs(data.qpos - q0)))
        saturated = bool(np.any(np.abs(data.act) >= SATURATED * limits))
        if not np.isfinite(amp[k]) or amp[k] > DIVERGED_RAD or saturated:
            diverged = True
            amp = amp[: k + 1]
            break
    t = np.arange(len(amp)) * cfg.dt
    growth = fitted_growth(t, amp) if len(amp) > 1 else float("inf")
    if diverged and t[-1] < SKIP_S + 3 * WINDOW_S:
        growth = float("inf")  # gone within the transient: violently unstable
    if saturated:
        growth = float("inf")  # an actuator driven to its limit: the loop has run away, whatever q shows
    # A limit cycle (the linear loop unstable, held by the nonlinearities) ends far above the offset it
    # started from without a positive fitted growth: it grew all the same.
    late = amp[t >= t[-1] - 1.0] if len(amp) else amp
    grew = bool(len(late) and late.max() > GREW_FACTOR * offset)
    return {
        "delay_steps": delay_steps,
        "growth_per_s": growth,
        "diverged": diverged,
        "saturated": saturated,
        "limit_cycle": grew and not diverged,
        "final_amplitude_rad": float(amp[-1]),
        "unstable": diverged or grew or growth > GROWTH_THRESHOLD,
    }


def bisect_onset(unstable: Callable[[int], bool], max_steps: int) -> int | None:
    """The smallest delay [steps] in 0..max_steps at which ``unstable`` holds, by bisection over whole steps
    (assuming stable below it and unstable above); None if stable at max_steps."""
    lo, hi = 0, max_steps
    if unstable(lo):
        return 0
    if not unstable(hi):
        return None
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if unstable(mid):
            hi = mid
        else:
            lo = mid
    return hi


def run_delay_margin(
    cfg: SystemConfig,
    out_dir: Path,
    link: str,
    max_delay_s: float = MAX_DELAY_S,
    run_s: float = RUN_S,
    map_rates_hz: tuple[float, ...] = (25.0, 50.0, 100.0, 200.0, 500.0),
) -> dict[str, Any]:
    """Sweep the delay on ``link``; write results.json, delay_margin.png and stability_map.png."""
    check_delay_margin(cfg, link)
    out_dir.mkdir(parents=True, exist_ok=True)
    model = ArmModel(get_robot(cfg.robot))
    K, B = joint_gains(model, Desired.from_config(cfg), np.array(cfg.q0))
    arm = linear_arm(cfg)
    max_steps = round(max_delay_s / cfg.dt)

    def radius(d: int, c: SystemConfig = cfg) -> float:
        return spectral_radius(arm, loop_for(c, K, B, link, d))

    predicted = next((d for d in range(max_steps + 1) if radius(d) >= 1.0), None)
    progress(
        f"delay-margin {cfg.robot} {link}: predicted onset "
        f"{'beyond the sweep' if predicted is None else f'{predicted} steps ({predicted * cfg.dt * 1e3:g} ms)'}"
    )
    runs: dict[int, dict[str, Any]] = {}

    def measured_unstable(d: int) -> bool:
        if d not in runs:
            runs[d] = measure(cfg, link, d, run_s)
            r = runs[d]
            why = (
                " (actuator at its limit)"
                if r["saturated"]
                else " (diverged)"
                if r["diverged"]
                else f" (sustained at {r['final_amplitude_rad']:.3g} rad)"
                if r["limit_cycle"]
                else ""
            )
            progress(
                f"  {link} delay {d * cfg.dt * 1e3:g} ms: growth {r['growth_per_s']:+.3g}/s{why} -> "
                f"{'unstable' if r['unstable'] else 'stable'}"
            )
        return bool(runs[d]["unstable"])

    measured = bisect_onset(measured_unstable, max_steps)
    # A coarse grid around the onset for the figure (measured and predicted growth).
    top = max(predicted or 0, measured or 0, 2) * 2
    grid = sorted(set(np.unique(np.linspace(0, min(top, max_steps), 9).round().astype(int)).tolist()))
    for d in grid:
        measured_unstable(d)
    delays = sorted(runs)

    def predicted_growth(d: int) -> float | None:
        # The local links' model carries every delayed sensing and command in its state (3n + n per step):
        # far beyond the onset it would take gigabytes for a number nobody needs.
        if link == "local" and d > 4 * max(predicted or 1, 1) + 8:
            return None
        return growth_rate_per_s(arm, loop_for(cfg, K, B, link, d))

    curve = [
        {
            "delay_s": d * cfg.dt,
            "measured_growth_per_s": runs[d]["growth_per_s"],
            "predicted_growth_per_s": predicted_growth(d),
            "measured_unstable": runs[d]["unstable"],
        }
        for d in delays
    ]
    # Stability map (theory): spectral radius over delay and decoupler rate.
    map_delays = np.unique(np.linspace(0, min(max(top, 4), max_steps), 25).round().astype(int))
    rates = [r for r in map_rates_hz if abs(cfg.rate_hz / r - round(cfg.rate_hz / r)) < 1e-9]
    stability_map = [
        [
            growth_rate_per_s(arm, loop_for(replace(cfg, decoupler_rate_hz=r, schedule_rate_hz=r), K, B, link, int(d)))
            for d in map_delays
        ]
        for r in rates
    ]
    result: dict[str, Any] = {
        "robot": cfg.robot,
        "link": link,
        "decoupler_rate_hz": cfg.decoupler_rate_hz,
        "peer_hold": cfg.peer_hold,
        "decoupler": cfg.decoupler,
        "dt_s": cfg.dt,
        "predicted_margin_s": None if predicted is None else predicted * cfg.dt,
        "measured_margin_s": None if measured is None else measured * cfg.dt,
        # Both at one step say only "stable without delay, unstable at the first step": not a comparison.
        "resolved": not (predicted is not None and measured is not None and max(predicted, measured) <= 1),
        "relative_difference": (
            (measured - predicted) / predicted if predicted and measured and max(predicted, measured) > 1 else None
        ),
        "curve": curve,
        "map": {"delays_s": (map_delays * cfg.dt).tolist(), "rates_hz": rates, "growth_per_s": stability_map},
        "model": "linearized at q0; no Coulomb friction or saturation (docs/theory.md, delay margins)",
    }
    (out_dir / "results.json").write_text(json.dumps(result, indent=2))
    from dicontrol.experiments.figures import plot_delay_margin, plot_stability_map

    plot_delay_margin(result, out_dir / "delay_margin.png")
    plot_stability_map(result, out_dir / "stability_map.png")
    return result


def margin_verdict(
    results: dict[str, dict[str, Any]], tolerance: float = MARGIN_TOLERANCE
) -> tuple[list[str], list[str]]:
    """Judge measured against predicted margins, per link class of ``results`` (run_delay_margin's results by
    link); return (failures, notes): a failure is an onset outside ``tolerance`` (relative) or one found by
    only one of the two; a note says a comparison is not possible (both at one control step)."""
    failures, notes = [], []
    for link, r in results.items():
        d = r["relative_difference"]
        if not r["resolved"]:
            notes.append(
                f"the {link} links' margin is one control step in theory and measured alike: the sweep "
                "over whole steps cannot compare them further"
            )
        elif r["predicted_margin_s"] is None or r["measured_margin_s"] is None:
            failures.append(
                f"the {link} links: no onset within the sweep "
                f"({'predicted' if r['predicted_margin_s'] is None else 'measured'}); nothing to "
                "compare (--max-delay sweeps further)"
            )
        elif d is not None and abs(d) > tolerance:
            failures.append(
                f"the {link} links' measured onset is {100 * d:+.1f} % from the prediction "
                f"(acceptance: within {tolerance:.0%})"
            )
    return failures, notes


def _margin_line(link: str, result: Mapping[str, Any]) -> str:
    """One link class's margins in words (results.json keeps the numbers)."""
    which = "peer (angle)" if link == "angle" else "own (local)"
    measured, predicted, d = (result[k] for k in ("measured_margin_s", "predicted_margin_s", "relative_difference"))

    def ms(v: float | None) -> str:
        return "none found" if v is None else f"{1e3 * v:.0f} ms"

    off = "" if d is None else f" ({100 * d:+.1f} %)"
    return f"delay margin of the {which} links: measured {ms(measured)}, predicted {ms(predicted)}{off}"


def run_delay_margins(
    cfg: SystemConfig,
    out_dir: Path,
    links: tuple[str, ...] = LINKS,
    max_delay_s: float = MAX_DELAY_S,
    run_s: float = RUN_S,
) -> ExperimentResult:
    """Run the sweep for each link class of ``links`` (each in its own folder of ``out_dir`` when there are
    several); its fields: ``results`` by link, their ``summary`` (margins and, for both, angle over local),
    and margin_verdict's ``failures`` and ``notes``; passed without a failure."""
    results = {
        link: run_delay_margin(
            cfg, out_dir / link if len(links) > 1 else out_dir, link, max_delay_s=max_delay_s, run_s=run_s
        )
        for link in links
    }
    summary: dict[str, Any] = {
        link: {k: r[k] for k in ("predicted_margin_s", "measured_margin_s", "relative_difference")}
        for link, r in results.items()
    }
    if len(links) > 1 and results["angle"]["measured_margin_s"] and results["local"]["measured_margin_s"]:
        summary["angle_over_local"] = results["angle"]["measured_margin_s"] / results["local"]["measured_margin_s"]
    failures, notes = margin_verdict(results)
    lines = tuple(_margin_line(link, results[link]) for link in links)  # notes and failures: on stderr
    if "angle_over_local" in summary:
        lines += (f"  the peer links' margin is {summary['angle_over_local']:.1f} times the own links'",)
    return ExperimentResult(
        "delay-margin",
        {"results": results, "summary": summary, "failures": failures, "notes": notes},
        not failures,
        lines,
    )
