"""`dic experiment contact`: the arm pressed into a surface, the force and the contact's delay margin beside
the theory.

The arm starts with its tip sphere a gap in front of the surface (the first ``--environment``: a wall, a
table, or a box's face; without one, a soft block the tip alone reaches first); then `dic set` pose requests
move its equilibrium along the line into the surface, to ``depth`` behind it, in ``--approach`` seconds (one
request every 50 ms, smoothed by the agents' set filter, franka_ros's first-order filter: 63 % in 0.2 s).
Measured on the distributed system, from the plant's ground truth (plant/contact) and the orchestrator's
wrench estimate:

- the steady normal force against coupler.contact's k_n k_w / (k_n + k_w) depth, with the decoupler and then
  without it (the PD loops alone: k_n from the PD-only stiffness);
- the approach: the peak force over the steady one, the bounces (contact lost after the first touch), the
  time the force takes to stay within 2 % of its final value;
- the contact delay margin: the delay on the angle links (and, with ``--pd-loop agent``, on each joint's own
  sense and cmd links) at which the pressed arm goes unstable. Predicted by the delay-margin model linearized
  at the pressed posture with the surface's stiffness and damping at the tip (J_c^T n k_w n^T J_c in joint
  space: coupler/contact.py, coupler/delay_margin.py); measured by bisection over in-process lockstep runs
  started a third of the penetration out of the pressed posture (dicontrol/experiments/delay_margin.py).
  ``--impair`` rules act on the force's run, not on the margin's (each of its runs sets its own delays).
"""

from __future__ import annotations

import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from coupler.contact import contact_force, contact_joint_impedance, normal_stiffness
from coupler.delay_margin import LinearArm
from coupler.impedance import pd_only_cartesian_stiffness
from coupler.loop_stability import growth_rate_per_s, spectral_radius
from dicontrol.common.errors import ConfigError, DicError
from dicontrol.config.command_defaults import CONTACT_APPROACH_S, CONTACT_DEPTH_M, CONTACT_GAP_M, MAX_DELAY_S
from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.delay_margin import MARGIN_TOLERANCE, bisect_onset, linear_arm, loop_for, measure
from dicontrol.experiments.harness import launched, progress
from dicontrol.experiments.result import ExperimentResult
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.contact_model import SURFACE_GEOM, TIP_GEOM
from dicontrol.model.mujoco_model import load_mujoco_model, model_facts
from dicontrol.model.robots import get_robot
from dicontrol.model.surfaces import Surface, facing, parse_surface
from orchestrator.gain_schedule import Desired, joint_gains
from orchestrator.posture import solve_pose

DEPTH_M = CONTACT_DEPTH_M  # the equilibrium behind the surface: large against friction, small against section
# 4's error (about 1 % per cm without --stiffness-correction)
GAP_M = CONTACT_GAP_M  # the tip sphere's gap to the default surface at the start
SURFACE_STIFFNESS = 5000.0  # [N/m], the default surface's
SURFACE_DAMPING = 10.0  # [N s/m]; a block, not a wall (a wall or a table as wide as the arm's reach cuts through
# its lower links), and frictionless: friction's stick pins the tip (coupler/contact.py), which
# on planar3r puts the contact's margin beyond a 300 ms sweep, measured and predicted alike
NORMALS = ("-x", "+z", "-z", "-y", "+y", "+x")  # the default surface's normals, tried in this order
BLOCK_M = (0.1, 0.2)  # the default surface, a block: its thickness along the normal and its width [m]
LINK_CLEARANCE_M = 0.02  # the default surface must be this much farther from every link than from the tip
WINDOW_S = 3.0  # simulation seconds recorded after each change
STEADY_S = 0.3  # the steady force: the mean over the last this many seconds
SETTLE_BAND = 0.02  # the approach has settled once the force stays within this share of its final value
FORCE_TOLERANCE = 0.03  # acceptance: the steady force within 3 % of the theory (decoupler on and off)
MARGIN_RUN_S = 4.0  # simulated seconds of each margin run
APPROACH_S = CONTACT_APPROACH_S  # the equilibrium's move along the line into the surface [s] ...
APPROACH_STEP_S = 0.05  # ... one pose request every this many seconds (the agents' set filter smooths them)


def default_surface(cfg: SystemConfig, gap: float = GAP_M) -> str:
    """A soft block whose face is ``gap`` [m] in front of the tip sphere at q0, along the first of NORMALS whose
    block the tip reaches LINK_CLEARANCE_M before any link. Raises ConfigError when none does (give
    --environment)."""
    spec = get_robot(cfg.robot)
    q0 = np.array(cfg.q0, dtype=float)
    tip = ArmModel(spec).ee_position(q0)
    for normal in NORMALS:
        axis, sign = "xyz".index(normal[1]), 1.0 if normal[0] == "+" else -1.0
        centre = tip.copy()
        centre[axis] -= sign * (cfg.tip_radius_m + gap + BLOCK_M[0] / 2)
        size = [BLOCK_M[1]] * 3
        size[axis] = BLOCK_M[0]
        text = (
            f"box:x={centre[0]:.6f},y={centre[1]:.6f},z={centre[2]:.6f},sx={size[0]:g},sy={size[1]:g},"
            f"sz={size[2]:g},stiffness={SURFACE_STIFFNESS:g},damping={SURFACE_DAMPING:g},friction=0"
        )
        model = load_mujoco_model(spec, (parse_surface(text),), cfg.tip_radius_m)
        data = mujoco.MjData(model)
        data.qpos[:] = q0
        mujoco.mj_forward(model, data)
        block, tip_geom = model.geom(SURFACE_GEOM.format(0)).id, model.geom(TIP_GEOM).id
        fromto = np.zeros(6)
        others = [int(model.pair_geom2[p]) for p in range(model.npair) if int(model.pair_geom2[p]) != tip_geom]
        clear = min((mujoco.mj_geomDistance(model, data, block, g, 1.0, fromto) for g in others), default=1.0)
        if clear > gap + LINK_CLEARANCE_M:
            return text
    raise ConfigError(
        f"no block along {', '.join(NORMALS)} in front of {cfg.robot}'s tip at q0 is reached by the "
        f"tip {LINK_CLEARANCE_M * 1e3:g} mm before every link: give the surface (--environment)"
    )


def pressed_surface(cfg: SystemConfig) -> Surface:
    """The surface the experiment presses: the configuration's first, a wall, a table, or the face of a box the
    tip looks at from the start posture."""
    tip = ArmModel(get_robot(cfg.robot)).ee_position(np.array(cfg.start_posture, dtype=float))
    return facing(cfg.surfaces[0], tip.tolist())


def predictions(cfg: SystemConfig, surface: Surface, depth: float, q_touch: np.ndarray) -> dict[str, Any]:
    """The steady normal force [N] and penetration [m], with and without the decoupler, at the posture
    ``q_touch`` [rad] (the tip on the surface), and the arm's stiffness along the normal [N/m]."""
    spec = get_robot(cfg.robot)
    model = ArmModel(spec)
    J = model.task_jacobian(q_touch)
    L = list(model.task_space.loadable)
    names = tuple(spec.task[i] for i in L)
    normal = np.array(surface.normal_vector())
    K_x = np.diag(cfg.stiffness)
    K_theta, _ = joint_gains(model, Desired.from_config(cfg), q_touch)
    stuck = surface.friction > 0  # the tip touches moving along the normal only: friction holds it (checked)
    out: dict[str, Any] = {"friction": "stick" if stuck else "none"}
    for name, K in (("decoupler", K_x[np.ix_(L, L)]), ("pd_only", pd_only_cartesian_stiffness(J[L], K_theta))):
        k_n, tangential = normal_stiffness(K, names, normal, stuck)
        force, pen = contact_force(k_n, surface.stiffness, depth)
        t_force = float(np.linalg.norm(tangential) * (depth - pen))
        out[name] = {
            "arm_stiffness_n_per_m": k_n,
            "force_n": force,
            "penetration_m": pen,
            "tangential_force_n": t_force,
            # beyond the friction cone the tip slides: the theory above (stick) does not hold
            "within_friction_cone": bool(not stuck or t_force <= surface.friction * force),
        }
    return out


def approach_metrics(t: np.ndarray, force: np.ndarray, steady: float) -> dict[str, Any]:
    """From the normal force [N] at times t [s] (from the request on): first touch, peak over steady,
    bounces (the contact lost after the first touch), settling time into SETTLE_BAND of ``steady``."""
    touching = force > 0.0
    if not touching.any():
        return {"touch_s": None, "peak_over_steady": None, "bounces": 0, "settle_s": None}
    first = int(np.argmax(touching))
    bounces = int(np.count_nonzero(touching[first:-1] & ~touching[first + 1 :]))
    outside = np.abs(force - steady) > SETTLE_BAND * abs(steady)
    last_out = int(np.nonzero(outside)[0][-1]) if outside.any() else -1
    settled = last_out + 1 < len(t)
    return {
        "touch_s": float(t[first]),
        "peak_over_steady": float(force.max() / steady) if steady > 0 else None,
        "bounces": bounces,
        "settle_s": float(t[last_out + 1]) if settled else None,
    }


def _window(
    client: Any, run: Any, cfg: SystemConfig, surface: Surface, k_from: int, window_s: float
) -> dict[str, np.ndarray]:
    """Record ``window_s`` of simulation from step k_from: normal force, estimate, penetration, posture."""
    last = k_from
    horizon = round(window_s / cfg.dt)
    while last < k_from + horizon:
        run.check()
        last = run.wait_pair(last + 1)[0].k
    normal = np.array(surface.normal_vector())
    contacts = [c for c in client.contacts_since(k_from)]
    estimates = [e for e in client.estimates_since(k_from)]
    pairs = client.pairs_since(k_from)
    return {
        "t": np.array([(c.k - k_from) * cfg.dt for c in contacts]),
        "force": np.array([float(np.dot(c.force, normal)) for c in contacts]),
        "penetration": np.array([c.penetration[0] for c in contacts]),
        "t_estimate": np.array([(e.k - k_from) * cfg.dt for e in estimates]),
        "estimate": np.array([float(np.dot(e.force, normal)) for e in estimates]),
        "q": np.array([p[0].q for p in pairs]),
    }


def _steady(t: np.ndarray, values: np.ndarray) -> float:
    if len(values) == 0:
        raise DicError("no contact messages were recorded (is the plant publishing plant/contact?)")
    return float(values[t >= t[-1] - STEADY_S].mean())


def contact_margin(
    cfg: SystemConfig,
    surface: Surface,
    q_target: np.ndarray,
    q_pressed: np.ndarray,
    penetration: float,
    link: str,
    max_delay_s: float,
    run_s: float = MARGIN_RUN_S,
) -> dict[str, Any]:
    """The pressed arm's delay margin on ``link``: predicted (linearized with the surface) and measured, each
    delay's run lasting ``run_s`` of simulation [s]."""
    if surface.stiffness is None:
        raise ConfigError(
            "the contact delay margin needs a soft surface (a stiffness): a rigid one has no "
            "linear model (give --no-margin)"
        )
    spec = get_robot(cfg.robot)
    model = ArmModel(spec)
    at = replace(cfg, q0=tuple(q_target.tolist()))
    K, B = joint_gains(model, Desired.from_config(at), q_pressed)
    plain = linear_arm(replace(cfg, q0=tuple(q_pressed.tolist())))
    normal = np.array(surface.normal_vector())
    J_c = model.jacobian6(q_pressed)[:3]  # the force passes through the sphere's centre, the site
    # Friction holds the tip while the loop is stable (stick): pinned, as MuJoCo's friction rows stop a slip
    # within a few physics steps; modelled as a spring at a quarter of the physics rate (coupler/contact.py).
    pin = (plain.M, 0.25 * cfg.physics_rate_hz) if surface.friction > 0 else None
    Kc, Bc = contact_joint_impedance(J_c, normal, surface.stiffness, surface.damping, pin)
    arm = LinearArm(plain.M, plain.G, plain.viscous, plain.actuator_lag_s, Kc, Bc)
    max_steps = round(max_delay_s / cfg.dt)
    predicted = next(
        (d for d in range(max_steps + 1) if spectral_radius(arm, loop_for(at, K, B, link, d)) >= 1.0), None
    )
    progress(
        f"  contact margin, {link} links: predicted "
        f"{'beyond the sweep' if predicted is None else f'{predicted * cfg.dt * 1e3:g} ms'}"
    )
    # Start a third of the penetration out of the pressed posture, along the normal: in contact throughout.
    push = np.linalg.lstsq(J_c, normal * penetration / 3.0, rcond=None)[0]
    start = q_pressed + push
    runs: dict[int, dict[str, Any]] = {}

    def unstable(d: int) -> bool:
        if d not in runs:
            runs[d] = measure(at, link, d, run_s, rest=q_pressed, start=start)
            progress(
                f"    {link} delay {d * cfg.dt * 1e3:g} ms: growth {runs[d]['growth_per_s']:+.3g}/s -> "
                f"{'unstable' if runs[d]['unstable'] else 'stable'}"
            )
        return bool(runs[d]["unstable"])

    measured = bisect_onset(unstable, max_steps)
    for d in np.unique(np.linspace(0, min(2 * max(predicted or 0, measured or 0, 2), max_steps), 7).round()):
        unstable(int(d))  # a few more for the figure

    def predicted_growth(d: int) -> float | None:
        # The local links' model carries every delayed sensing and command in its state (4n per step): far
        # beyond the onset it would take gigabytes for a number nobody needs (as in delay_margin.py).
        if link == "local" and d > 4 * max(predicted or 1, 1) + 8:
            return None
        return growth_rate_per_s(arm, loop_for(at, K, B, link, d))

    curve = [
        {
            "delay_s": d * cfg.dt,
            "measured_growth_per_s": r["growth_per_s"],
            "predicted_growth_per_s": predicted_growth(d),
            "measured_unstable": r["unstable"],
        }
        for d, r in sorted(runs.items())
    ]
    rel = (measured - predicted) / predicted if predicted and measured and max(predicted, measured) > 1 else None
    both_beyond = predicted is None and measured is None  # stable across the sweep, in theory and measured
    return {
        "link": link,
        "predicted_s": None if predicted is None else predicted * cfg.dt,
        "measured_s": None if measured is None else measured * cfg.dt,
        "relative_difference": rel,
        "max_delay_s": max_delay_s,
        # one control step in both: the sweep over whole steps cannot compare them further (agreed so far)
        "resolved": not (predicted is not None and measured is not None and max(predicted, measured) <= 1),
        "within_tolerance": both_beyond or predicted == measured or (rel is not None and abs(rel) <= MARGIN_TOLERANCE),
        "curve": curve,
        "robot": cfg.robot,
        "decoupler_rate_hz": cfg.decoupler_rate_hz,
        "peer_hold": cfg.peer_hold,
        "runs": [
            {"delay_s": d * cfg.dt, **{k: v for k, v in r.items() if k != "delay_steps"}}
            for d, r in sorted(runs.items())
        ],
    }


def run_contact(
    cfg: SystemConfig,
    out_dir: Path,
    depth: float = DEPTH_M,
    gap: float = GAP_M,
    margins: bool = True,
    max_delay_s: float = MAX_DELAY_S,
    window_s: float = WINDOW_S,
    approach_s: float = APPROACH_S,
    margin_run_s: float = MARGIN_RUN_S,
) -> ExperimentResult:
    """Run the experiment (module docstring); write results.json, contact.png and margin_<link>.png. The
    equilibrium moves along the line to its target in ``approach_s`` [s]; each phase (the approach, then
    without the decoupler) is recorded for ``window_s`` of simulation."""
    if not (0 < depth <= 0.1) or not (0 < gap <= 0.1):
        raise ConfigError(f"--depth and --gap must be in (0, 0.1] m, got {depth:g} and {gap:g}")
    if not (0 <= approach_s < window_s):
        raise ConfigError(f"--approach must be in [0, {window_s:g}) s (the window recorded), got {approach_s:g}")
    if not cfg.decoupler:
        raise ConfigError("the contact experiment runs with the decoupler and then without it: give no --no-decoupler")
    if not cfg.environment:
        cfg = replace(cfg, environment=(default_surface(cfg, gap),))
    surface = pressed_surface(cfg)
    if margins and surface.stiffness is None:
        raise ConfigError(
            f"{surface.text} is rigid: the contact delay margin needs a soft surface (a stiffness), "
            "a rigid one has no linear model; give it a stiffness, or --no-margin"
        )
    spec = get_robot(cfg.robot)
    model = ArmModel(spec)
    limits = model_facts(spec).joint_limits
    q0 = np.array(cfg.start_posture, dtype=float)
    tip = model.ee_position(q0)
    start_gap = -surface.penetration(tip.tolist(), cfg.tip_radius_m)
    if start_gap <= 0:
        raise ConfigError(
            f"the tip sphere starts {-start_gap * 1e3:.3g} mm inside {surface.text}: start in front "
            "of it (--q0, or move the surface)"
        )
    inward = -np.array(surface.normal_vector())
    try:
        q_touch = solve_pose(model, tuple((tip + inward * start_gap).tolist()), q0, limits)
        pose = tuple((tip + inward * (start_gap + depth)).tolist())
        q_target = solve_pose(model, pose, q0, limits)
    except DicError as exc:
        raise ConfigError(f"the equilibrium {depth * 1e3:g} mm behind {surface.text}: {exc}") from None
    theory = predictions(cfg, surface, depth, q_touch)
    # Ground truth every step (the approach's bounces are a few ms long), the estimate every decoupler period.
    cfg = replace(cfg, state_rate_hz=cfg.rate_hz, estimate_rate_hz=cfg.decoupler_rate_hz)
    out_dir.mkdir(parents=True, exist_ok=True)
    wall0 = time.monotonic()
    phases: dict[str, dict[str, np.ndarray]] = {}
    with launched(cfg, out_dir, f"contact on {cfg.robot}: pressing {surface.text} {depth * 1e3:g} mm deep") as h:
        client, run = h.client, h.run
        run.settle(np.zeros(len(spec.task)), 1e-3, 1e-3, min_s=0.5)
        progress(
            f"  tip {start_gap * 1e3:.2f} mm in front of the surface; equilibrium to {depth * 1e3:g} mm behind "
            f"it (pose {np.round(pose, 4).tolist()})"
        )
        k0 = run.wait_pair(0)[0].k
        # Along the line from the tip to the target: a pose request every APPROACH_STEP_S of simulation.
        steps = max(1, round(approach_s / APPROACH_STEP_S))
        for i in range(1, steps + 1):
            if i > 1:
                run.wait_pair(k0 + round((i - 1) * APPROACH_STEP_S / cfg.dt))
            client.set(pose=(tip + inward * (start_gap + depth) * i / steps).tolist())
        phases["decoupler"] = _window(client, run, cfg, surface, k0, window_s)
        progress("  without the decoupler (the PD loops alone)")
        k1 = run.wait_pair(0)[0].k
        client.set(decoupler=False)
        phases["pd_only"] = _window(client, run, cfg, surface, k1, window_s)
        h_stats = h.stats_summary()
    result: dict[str, Any] = {
        "experiment": "contact",
        "robot": cfg.robot,
        "surface": surface.text,
        "depth_m": depth,
        "start_gap_m": start_gap,
        "pose": list(pose),
        "q_target": q_target.tolist(),
        "pd_loop": cfg.pd_loop,
        "stiffness_correction": cfg.stiffness_correction,
        "theory": theory,
    }
    for name, ph in phases.items():
        steady = _steady(ph["t"], ph["force"])
        est = _steady(ph["t_estimate"], ph["estimate"]) if len(ph["estimate"]) else None
        predicted = theory[name]["force_n"]
        result[name] = {
            "force_measured_n": steady,
            "force_predicted_n": predicted,
            "relative_error": (steady - predicted) / predicted,
            "force_estimated_n": est,
            "estimate_error_n": None if est is None else est - steady,
            "penetration_measured_m": _steady(ph["t"], ph["penetration"]),
            "penetration_predicted_m": theory[name]["penetration_m"],
        }
        metrics = approach_metrics(ph["t"], ph["force"], steady)
        # the approach is the first phase's; the second starts in contact: only its settling means anything
        result[name].update(metrics if name == "decoupler" else {"settle_s": metrics["settle_s"]})
    result["decoupler"]["approach_s"] = approach_s
    on = result["decoupler"]
    result.update(force_measured_n=on["force_measured_n"], force_predicted_n=on["force_predicted_n"])
    q_pressed = phases["decoupler"]["q"][-round(STEADY_S / cfg.dt) :].mean(axis=0)
    margin_links = (("angle", "local") if cfg.pd_loop == "agent" else ("angle",)) if margins else ()
    if margin_links and cfg.impairments:
        progress(
            "  the margins are swept without the --impair rules (each run sets its own delays); the force "
            "above was measured with them"
        )
    result["margins_impaired"] = False  # the sweep's runs carry only their own delays
    result["margins"] = [
        contact_margin(
            cfg, surface, q_target, q_pressed, max(on["penetration_measured_m"], 1e-5), link, max_delay_s, margin_run_s
        )
        for link in margin_links
    ]
    angle = next((m for m in result["margins"] if m["link"] == "angle"), None)
    result.update(
        contact_margin_predicted_s=None if angle is None else angle["predicted_s"],
        contact_margin_measured_s=None if angle is None else angle["measured_s"],
    )
    result["passed"] = bool(
        all(abs(result[p]["relative_error"]) <= FORCE_TOLERANCE for p in phases)
        and all(m["within_tolerance"] for m in result["margins"])
    )
    result.update(wall_s=time.monotonic() - wall0, exit_codes=h.exit_codes, config=cfg.to_dict(), **h_stats)
    (out_dir / "results.json").write_text(json.dumps(result, indent=2))
    from dicontrol.experiments.figures import plot_contact, plot_delay_margin

    plot_contact(result, phases, out_dir / "contact.png")
    for m in result["margins"]:
        plot_delay_margin(
            {
                **m,
                "predicted_margin_s": m["predicted_s"],
                "measured_margin_s": m["measured_s"],
                "link": f"{m['link']} (pressed into the surface)",
            },
            out_dir / f"margin_{m['link']}.png",
        )
    return ExperimentResult("contact", result, bool(result["passed"]), tuple(summary(result)))


def summary(result: dict[str, Any]) -> list[str]:
    """The experiment's findings, one line each."""
    lines = [
        f"contact, {result['robot']} ({result['pd_loop']} split), pressing {result['surface']} with the "
        f"equilibrium {result['depth_m'] * 1e3:g} mm behind it"
    ]
    for name, label in (("decoupler", "with the decoupler"), ("pd_only", "PD loops alone")):
        r = result[name]
        est = "" if r["force_estimated_n"] is None else f"; estimated {r['force_estimated_n']:.3f} N"
        lines.append(
            f"  {label}: {r['force_measured_n']:.3f} N measured, {r['force_predicted_n']:.3f} N predicted "
            f"({100 * r['relative_error']:+.2f} %){est}"
        )
        th = result["theory"][name]
        if not th["within_friction_cone"]:
            lines.append(
                f"    the theory holds the tip by friction ({th['tangential_force_n']:.3f} N along the "
                "surface), more than the friction cone gives: the tip slides, and the stick theory does not "
                "apply"
            )
        settle = "not within the window" if r["settle_s"] is None else f"{r['settle_s']:.2f} s"
        if "bounces" in r:
            peak = "-" if r["peak_over_steady"] is None else f"{r['peak_over_steady']:.2f}"
            touch = "never touched" if r["touch_s"] is None else f"touched after {r['touch_s']:.2f} s"
            lines.append(f"    approach: {touch}, peak/steady {peak}, {r['bounces']} bounces, settled in {settle}")
        else:
            lines.append(f"    settled in {settle}")
    for m in result["margins"]:
        pred = "beyond the sweep" if m["predicted_s"] is None else f"{m['predicted_s'] * 1e3:g} ms"
        meas = "beyond the sweep" if m["measured_s"] is None else f"{m['measured_s'] * 1e3:g} ms"
        lines.append(f"  contact delay margin, {m['link']} links: {meas} measured, {pred} predicted")
    lines.append(
        f"  acceptance (force within {100 * FORCE_TOLERANCE:g} %, margins within "
        f"{100 * MARGIN_TOLERANCE:g} %): {'PASS' if result['passed'] else 'FAIL'}"
    )
    return lines
