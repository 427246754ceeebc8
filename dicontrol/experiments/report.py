"""`dic report`: the paper's experiments on every robot given, as one Markdown report."""

from __future__ import annotations

import functools
import json
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from coupler.impedance import cartesian_inertia
from dicontrol.common.arm_model import ArmModel
from dicontrol.common.config import SystemConfig
from dicontrol.common.errors import ConfigError
from dicontrol.common.robots import REPORT_ROBOTS, get_robot
from dicontrol.experiments.arm_picture import render_arm
from dicontrol.experiments.contact import run_contact
from dicontrol.experiments.delay_margin import run_delay_margin
from dicontrol.experiments.figures import unit_of
from dicontrol.experiments.harness import progress
from dicontrol.experiments.large_displacement import run_large_displacement
from dicontrol.experiments.path_following import run_path
from dicontrol.experiments.splits import run_splits
from dicontrol.experiments.splits import table as splits_table
from dicontrol.experiments.static_stiffness import run_static_stiffness
from dicontrol.experiments.step_response import run_step_response
from orchestrator.posture import optimize_posture
from orchestrator.resolve import resolve_config

EXPERIMENTS = ("picture", "static-stiffness", "step-response", "step-response with peer extrapolation",
               "step-response with second-order peer extrapolation",
               "step-response with inertia shaping", "large-displacement", "path (line)", "path (circle)",
               "delay margin of the peer links", "delay margin of the local links",
               "step-response under a typical impairment", "step-response under it, second-order hold",
               "both splits side by side", "contact",
               "optimize-posture", "static-stiffness at the optimized posture",
               "static-stiffness with the nullspace hold")

# The report's typical impairment of the peer links (issue: 10 ms +- 5 ms with 5 % loss).
TYPICAL_IMPAIRMENT = "angle:delay=10ms,jitter=5ms,loss=5%"


def shaping_inertia(robot: str, q0: tuple[float, ...]) -> tuple[float, ...]:
    """The report's inertia-shaping case: M_x = diag of the arm's own task inertia at q0 (doubles it)."""
    model = ArmModel(get_robot(robot))
    q = np.array(q0)
    return tuple(float(v) for v in np.diag(cartesian_inertia(model.task_jacobian(q), model.mass_matrix(q))))


def _reusable(sub: Path, key: dict[str, Any], reuse: bool) -> dict[str, Any] | None:
    """The results an earlier report left in ``sub`` for the same inputs, if ``reuse`` and they are there."""
    marker, saved = sub / "report_input.json", sub / "results.json"
    if reuse and marker.exists() and saved.exists() and json.loads(marker.read_text()) == key:
        progress(f"  reusing {saved}: an earlier run with the same configuration")
        return dict(json.loads(saved.read_text()))
    return None


def _run_cached(sub: Path, cfg: SystemConfig, reuse: bool, run: Callable[[SystemConfig, Path], dict[str, Any]],
                **kwargs: Any) -> dict[str, Any]:
    """run(cfg, sub, **kwargs), or its saved results when ``reuse`` finds the same inputs there."""
    key = {"config": cfg.to_dict(), "kwargs": kwargs, "experiment": run.__name__}
    cached = _reusable(sub, key, reuse)
    if cached is not None:
        return cached
    result = run(cfg, sub, **kwargs)
    (sub / "report_input.json").write_text(json.dumps(key))
    return result


def run_report(robots: list[str] | tuple[str, ...] = REPORT_ROBOTS, out_dir: Path = Path("out/report"),
               reuse: bool = False) -> Path:
    """Run every experiment for each robot with its defaults; write out_dir/report.md and return its path.

    With ``reuse``, an experiment whose results an earlier report left in out_dir for the same
    configuration is not run again (to finish an interrupted report; the code may have changed since).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict[str, Any]] = {}
    redundant = [r for r in robots if get_robot(r).extra is not None]
    total = len(robots) * (len(EXPERIMENTS) - 3) + 3 * len(redundant)
    counter = [0]
    t0 = time.monotonic()

    def announce(robot: str, name: str) -> None:
        counter[0] += 1
        progress(f"report [{counter[0]}/{total}] {robot}: {name} ({time.monotonic() - t0:.0f} s so far)")

    folders: dict[str, str] = {}  # an arm's name (its folder and section) -> how it was named (a settings file's path)
    for robot in robots:
        name = get_robot(robot).name
        if name in folders:
            raise ConfigError(f"the report's arms {folders[name]!r} and {robot!r} are both named {name!r}: rename one")
        folders[name] = robot
    for name, robot in folders.items():
        results[name] = _run_robot(robot, out_dir / name, reuse, functools.partial(announce, name))
    (out_dir / "report.json").write_text(json.dumps(results, indent=2, default=_jsonable))
    path = out_dir / "report.md"
    path.write_text(render_report(results))
    progress(f"report written to {path} ({time.monotonic() - t0:.0f} s)")
    return path


def _run_robot(robot: str, base: Path, reuse: bool, announce: Callable[[str], None]) -> dict[str, Any]:
    """Every experiment of the report on one robot, results keyed as render_report reads them."""
    cfg = resolve_config(robot)
    r: dict[str, Any] = {}
    announce("picture")
    base.mkdir(parents=True, exist_ok=True)
    picture, how = render_arm(robot, base / "arm.png")
    r["picture"] = {"file": None if picture is None else f"{base.name}/arm.png", "backend": how if picture else None,
                    "reason": None if picture else how}

    def step(key: str, name: str, sub: str, run: Callable[..., dict[str, Any]], run_cfg: SystemConfig,
             **kwargs: Any) -> None:
        announce(name)
        r[key] = _run_cached(base / sub, run_cfg, reuse, run, **kwargs)

    step("static", "static-stiffness", "static-stiffness", run_static_stiffness, cfg)
    step("step", "step-response", "step-response", run_step_response, cfg)
    step("step_foh", "step-response with peer extrapolation", "step-response-extrapolated", run_step_response,
         replace(cfg, peer_hold="first"))
    step("step_soh", "step-response with second-order peer extrapolation", "step-response-second-order",
         run_step_response, replace(cfg, peer_hold="second"))
    step("step_inertia", "step-response with inertia shaping", "step-response-inertia", run_step_response,
         resolve_config(robot, inertia=shaping_inertia(robot, cfg.q0)))
    step("large", "large-displacement", "large-displacement", run_large_displacement, cfg)
    for shape in ("line", "circle"):
        step(f"path_{shape}", f"path ({shape})", f"path-{shape}", run_path, cfg, shape=shape)
    for link in ("angle", "local"):
        step(f"margin_{link}", f"delay margin of the {'peer' if link == 'angle' else 'local'} links",
             f"delay-margin-{link}", run_delay_margin, cfg, link=link)
    from dicontrol.common.impairments import parse_rule

    impaired = replace(cfg, impairments=(parse_rule(TYPICAL_IMPAIRMENT).to_dict(),), seed=1)
    step("step_impaired", "step-response under a typical impairment", "step-response-impaired", run_step_response,
         impaired)
    step("step_impaired_soh", "step-response under it, second-order hold", "step-response-impaired-second-order",
         run_step_response, replace(impaired, peer_hold="second"))
    step("splits", "both splits side by side", "splits", run_splits, cfg)
    step("contact", "contact", "contact", run_contact, cfg)
    if get_robot(robot).extra is not None:
        announce("optimize-posture")
        r["posture"] = _postures(robot, cfg.q0, cfg.stiffness)
        q_opt = tuple(float(v) for v in r["posture"]["pd-error"]["q_after"])
        step("static_optimized", "static-stiffness at the optimized posture", "static-stiffness-optimized",
             run_static_stiffness, resolve_config(robot, q0=q_opt))
        step("static_nullspace", "static-stiffness with the nullspace hold", "static-stiffness-nullspace",
             run_static_stiffness, resolve_config(robot, redundancy="nullspace"))
    return r


def _postures(robot: str, q0: tuple[float, ...], stiffness: tuple[float, ...]) -> dict[str, Any]:
    model = ArmModel(get_robot(robot))
    return {obj: optimize_posture(model, np.array(q0), stiffness, objective=obj)._asdict()
            for obj in ("pd-error", "coupling")}


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.floating | np.bool_):
        return obj.item()
    raise TypeError(f"cannot write {type(obj).__name__} to JSON")


def _pct(x: float) -> str:
    return f"{100 * x:.2f} %"


def _pd_only(static: dict[str, Any]) -> float:
    """The PD-only prediction's error as the static experiment judges it (compliance when recorded)."""
    w = static["without_decoupler"]
    return float(w.get("compliance_error_vs_pd_only_prediction", w["error_vs_pd_only_prediction"]))


def _step_cell(st: dict[str, Any]) -> str:
    return _pct(st["rms_error_relative"][st["axis"]])


def _matrix(K: Any) -> str:
    return np.array2string(np.array(K), precision=2, suppress_small=True, max_line_width=140)


def render_report(results: dict[str, dict[str, Any]]) -> str:
    """The Markdown report from the experiments' results (figures linked by relative path)."""
    out = ["# Decentralized impedance control: the paper's experiments, measured", "",
           "Every number below was measured on the distributed system (one process per joint over Zenoh, "
           "MuJoCo plant) by `dic report`; theory is set beside it where the paper gives one. Step-response "
           "bound: RMS over 2 s below 3 % of the steady state; static bounds: 1 % with the decoupler, 2 % "
           "(compliance) from the PD-only prediction without.", "",
           "## Summary", "",
           "| robot | K_eff vs K_x, with decoupler | without (vs K_x) | without vs PD-only prediction "
           "| step RMS vs eq. 24 (held / first / second-order extrapolation) | with inertia shaping (held) "
           "| K_eff at largest load, uncorrected / eq. 41 |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for robot, r in results.items():
        s, st, sf, lg = r["static"], r["step"], r["step_foh"], r["large"]
        biggest = max(row["displacement_target"] for row in lg["rows"])
        un = next(x for x in lg["rows"] if not x["correction"] and x["displacement_target"] == biggest)
        co = next(x for x in lg["rows"] if x["correction"] and x["displacement_target"] == biggest)
        shaped = _step_cell(r["step_inertia"]) if "step_inertia" in r else "-"
        second = f" / {_step_cell(r['step_soh'])}" if "step_soh" in r else ""
        out.append(f"| {robot} | {_pct(s['with_decoupler']['error_vs_desired'])} "
                   f"| {_pct(s['without_decoupler']['error_vs_desired'])} "
                   f"| {_pct(_pd_only(s))} "
                   f"| {_step_cell(st)} / {_step_cell(sf)}{second} | {shaped} "
                   f"| {_pct(un['error'])} / {_pct(co['error'])} at {biggest:g} |")
    out.append("")
    for robot, r in results.items():
        out += _robot_section(robot, r)
    return "\n".join(out) + "\n"


def _robot_section(robot: str, r: dict[str, Any]) -> list[str]:
    s = r["static"]
    pic = r.get("picture") or {}
    if pic.get("file"):
        picture = [f"![{robot} at its start posture]({pic['file']})", "",
                   f"*{robot} at its start posture (MuJoCo's offscreen renderer, {pic['backend'].upper()}).*", ""]
    else:
        picture = [f"*No picture of {robot}: this machine has no OpenGL backend for MuJoCo's offscreen renderer "
                   f"({pic.get('reason', 'not tried')}). Debian's libegl1 and libgl1-mesa-dri, or libosmesa6, "
                   "provide one.*", ""]
    out = [f"## {robot}", "", *picture, f"q0 = {s['q0']}, task {', '.join(s.get('task_all', s['task']))}; "
           f"loaded and fitted: {', '.join(s['task'])}.", "",
           "### Static stiffness (figs. 4-5)", "",
           f"![force against displacement]({robot}/static-stiffness/force_displacement.png)", ""]
    m = len(s["task"])
    if m <= 3:
        out += ["| | desired | with decoupler | without decoupler | PD-only prediction |",
                "| --- | --- | --- | --- | --- |"]
        for i in range(m):
            for j in range(m):
                out.append(f"| K[{s['task'][i]},{s['task'][j]}] | {s['K_desired'][i][j]:.2f} "
                           f"| {s['with_decoupler']['K_eff'][i][j]:.2f} | {s['without_decoupler']['K_eff'][i][j]:.2f} "
                           f"| {s['K_pd_only_prediction'][i][j]:.2f} |")
    else:
        for label, K in (("desired", s["K_desired"]), ("with decoupler", s["with_decoupler"]["K_eff"]),
                         ("without decoupler", s["without_decoupler"]["K_eff"]),
                         ("PD-only prediction", s["K_pd_only_prediction"])):
            out += [f"{label} (order {', '.join(s['task'])}):", "", "```", _matrix(K), "```", ""]
    out += ["", f"Errors: with decoupler {_pct(s['with_decoupler']['error_vs_desired'])} from K_x; without, "
            f"{_pct(s['without_decoupler']['error_vs_desired'])} from K_x and {_pct(_pd_only(s))} (compliance) / "
            f"{_pct(s['without_decoupler']['error_vs_pd_only_prediction'])} (stiffness) from the PD-only "
            "prediction.", "",
            "### Step response against eq. 24 (figs. 6-7)", ""]
    cases = [("step", "decoupler holding peer data (the paper)", "step-response"),
             ("step_foh", "decoupler extrapolating peer angles with their velocity", "step-response-extrapolated"),
             ("step_soh", "decoupler extrapolating peer angles and velocities with their acceleration",
              "step-response-second-order"),
             ("step_inertia", "inertia shaping, M_x = diag of the arm's task inertia (held decoupler)",
              "step-response-inertia")]
    for key, label, sub in cases:
        if key not in r:
            continue
        st = r[key]
        others = ", ".join(f"{c}: {1e3 * e:.3f} {unit_of(c, milli=True)}" for c, e in st["rms_error"].items()
                           if c != st["axis"])
        out += [f"{label}: RMS difference over {st['window_s']:g} s along {st['axis']} "
                f"{_pct(st['rms_error_relative'][st['axis']])} of the steady state "
                f"(bound {_pct(st['tolerance'])}: {'met' if st['passed'] else 'not met'}); "
                f"coupling into the other coordinates, RMS against theory: {others}.", "",
                f"![step response]({robot}/{sub}/step_response.png)", ""]
    lg = r["large"]
    out += ["### Large displacements (section 4)", "",
            f"![stiffness against displacement]({robot}/large-displacement/large_displacement.png)", "",
            "| target displacement | K_eff uncorrected | eq. 39 | K_eff with eq. 41 |", "| --- | --- | --- | --- |"]
    for d in sorted({row["displacement_target"] for row in lg["rows"]}):
        un = next(x for x in lg["rows"] if not x["correction"] and x["displacement_target"] == d)
        co = next(x for x in lg["rows"] if x["correction"] and x["displacement_target"] == d)
        out.append(f"| {d:g} | {un['K_eff']:.1f} ({_pct(un['error'])}) | {un['K_eq39']:.1f} "
                   f"| {co['K_eff']:.1f} ({_pct(co['error'])}) |")
    for sk in lg.get("skipped", []):
        out.append(f"| {sk['displacement_target']:g} | not run: joint {sk['joint']} would need "
                   f"{100 * sk['torque_share']:.0f} % of its torque limit | | |")
    out.append("")
    paths = [(shape, r[f"path_{shape}"]) for shape in ("line", "circle") if f"path_{shape}" in r]
    if paths:
        out += ["### Gain scheduling along a motion", "",
                "| path | tracking RMS / max | K_x error along it, with decoupler (mean / max) "
                "| without: K_x range | without vs PD-only prediction (mean / max) |",
                "| --- | --- | --- | --- | --- |"]
        for shape, p in paths:
            w, wo = p["with_decoupler_K_x_rel_error"], p["without_decoupler_vs_prediction_rel_error"]
            lo, hi = p["without_decoupler_K_x_range"]
            out.append(f"| {shape}, {100 * p['amplitude_m']:g} cm in {p['period_s']:g} s "
                       f"| {1e3 * p['tracking_rms_m']:.1f} / {1e3 * p['tracking_max_m']:.1f} mm "
                       f"| {_pct(w['mean'])} / {_pct(w['max'])} | {lo:.0f} to {hi:.0f} "
                       f"| {_pct(wo['mean'])} / {_pct(wo['max'])} |")
        out.append("")
        out += [f"![{shape}]({robot}/path-{shape}/path.png)" for shape, _ in paths] + [""]
    out += _robustness_section(robot, r)
    if "posture" in r:
        out += _redundancy_section(r)
    out += _splits_section(robot, r)
    out += _contact_section(robot, r)
    return out


def _contact_section(robot: str, r: dict[str, Any]) -> list[str]:
    """The arm pressed into a surface: the force and the contact's delay margins, each beside its theory."""
    if "contact" not in r:
        return []
    c = r["contact"]
    out = ["### Contact: pressing a surface", "",
           f"`{c['surface']}`, the equilibrium {1e3 * c['depth_m']:g} mm behind it (docs/theory.md, contact). The "
           "force is the plant's ground truth in steady state; the estimate, the joints' torque sensors' "
           "(J^-T tau_ext); the theory, k_n k_w / (k_n + k_w) depth with k_n the arm's stiffness along the "
           "normal.", "",
           "| | measured | predicted | difference | estimated | settled in |", "| --- | --- | --- | --- | --- | --- |"]
    for key, label in (("decoupler", "with the decoupler"), ("pd_only", "PD loops alone")):
        p = c[key]
        est = "-" if p.get("force_estimated_n") is None else f"{p['force_estimated_n']:.3f} N"
        settle = "-" if p.get("settle_s") is None else f"{p['settle_s']:.2f} s"
        out.append(f"| {label} | {p['force_measured_n']:.3f} N | {p['force_predicted_n']:.3f} N "
                   f"| {_pct(p['relative_error'])} | {est} | {settle} |")
    a = c["decoupler"]
    if a.get("touch_s") is not None:
        out += ["", f"The approach: touched {a['touch_s']:.2f} s after the pose request, peak force "
                f"{a['peak_over_steady']:.2f} times the steady one, {a['bounces']} bounces."]
    if c.get("margins"):
        out += ["", "The contact's delay margin (the pressed arm, linearized with the surface at the tip):", "",
                "| links | predicted | measured |", "| --- | --- | --- |"]
        for m in c["margins"]:
            name = "peer angles (decoupler)" if m["link"] == "angle" else "own sense and cmd (PD and torque loops)"
            out.append(f"| {name} | {_ms(m['predicted_s'])} | {_ms(m['measured_s'])} |")
        out += ["", *[f"![contact margin, {m['link']}]({robot}/contact/margin_{m['link']}.png)" for m in c["margins"]]]
    out += ["", f"![contact force]({robot}/contact/contact.png)", ""]
    return out


def _splits_section(robot: str, r: dict[str, Any]) -> list[str]:
    """Both splits side by side: each joint's PD loop in its agent's process, or in its drive."""
    if "splits" not in r:
        return []
    return ["### Where each joint's loop runs: `--pd-loop agent` or `drive`", "",
            "With `agent` every control step is a round trip plant → agent → plant over Zenoh; with `drive` "
            "(the paper's split) each joint's PD and torque loops run in its drive, in the plant's process, and "
            "the agent sends set-point, gains and feed-forward once a decoupler period. Stiffness, step and "
            "margins in lockstep; the late share and CPU in real time at rest (docs/theory.md says why the "
            "margins differ).", "",
            splits_table(r["splits"]), "", f"![CPU per part and late share]({robot}/splits/splits.png)", ""]


def _ms(x: float | None) -> str:
    return "none within the sweep" if x is None else f"{1e3 * x:g} ms"


def _robustness_section(robot: str, r: dict[str, Any]) -> list[str]:
    """Delay margins, measured beside the linear theory, and the step response under a typical impairment."""
    out: list[str] = []
    margins = [(link, r[f"margin_{link}"]) for link in ("angle", "local") if f"margin_{link}" in r]
    if margins:
        out += ["### Robustness: delay margins", "",
                "Smallest delay on every link of a class at which the arm goes unstable (lockstep, whole control "
                "steps), measured from the growth of an oscillation after a 0.02 rad offset of every joint, beside "
                "the loop linearized at q0 (spectral radius over one decoupler period; docs/theory.md).", "",
                "| links | predicted | measured | difference |", "| --- | --- | --- | --- |"]
        for link, m in margins:
            diff = ("not resolved (one step)" if m.get("resolved") is False and m["measured_margin_s"] is not None
                    else "-" if m["relative_difference"] is None else f"{100 * m['relative_difference']:+.1f} %")
            name = "peer angles (decoupler)" if link == "angle" else "own sense and cmd (PD and torque loops)"
            out.append(f"| {name} | {_ms(m['predicted_margin_s'])} | {_ms(m['measured_margin_s'])} | {diff} |")
        out.append("")
        out += [f"![delay margin, {link}]({robot}/delay-margin-{link}/delay_margin.png)" for link, _ in margins]
        out += ["", f"![stability map]({robot}/delay-margin-angle/stability_map.png)", ""]
        a, loc = dict(margins).get("angle"), dict(margins).get("local")
        if a and loc and a["measured_margin_s"] and loc["measured_margin_s"]:
            at_least = "at least " if loc.get("resolved") is False else ""  # the local margin is one step or less
            ratio = a["measured_margin_s"] / loc["measured_margin_s"]
            out += [f"The peer links tolerate {at_least}{ratio:.0f} times the "
                    "delay of a joint's own loop: the network may sit between the joints' computers, not between "
                    "a joint's computer and its own actuator and sensors.", ""]
    cases = [(k, label) for k, label in (("step_impaired", "held decoupler"),
                                         ("step_impaired_soh", "second-order hold")) if k in r]
    if cases:
        out += [f"Step response with `--impair {TYPICAL_IMPAIRMENT}` (seed 1), RMS against eq. 24 along x:", "",
                "| decoupler | unimpaired | impaired |", "| --- | --- | --- |"]
        clean = {"step_impaired": r.get("step"), "step_impaired_soh": r.get("step_soh")}
        for key, label in cases:
            base = clean[key]
            out.append(f"| {label} | {'-' if base is None else _step_cell(base)} | {_step_cell(r[key])} |")
        out += ["", f"![step response, impaired]({robot}/step-response-impaired/step_response.png)", ""]
    return out


def _redundancy_section(r: dict[str, Any]) -> list[str]:
    out = ["### Redundancy (section 2)", "",
           "Posture search along the self-motion, predicted:", "",
           "| objective | posture | coupling index | PD-only stiffness error |", "| --- | --- | --- | --- |",
           f"| (start) | {np.round(r['posture']['pd-error']['q_before'], 4).tolist()} "
           f"| {r['posture']['pd-error']['coupling_before']:.3f} "
           f"| {_pct(r['posture']['pd-error']['pd_error_before'])} |"]
    for obj, c in r["posture"].items():
        out.append(f"| {obj} | {np.round(c['q_after'], 4).tolist()} | {c['coupling_after']:.3f} "
                   f"| {_pct(c['pd_error_after'])} |")
    out += ["", "Measured with static-stiffness, the error without the decoupler for each choice:", "",
            "| choice | with decoupler vs K_x | without, vs K_x | without, vs its PD-only prediction |",
            "| --- | --- | --- | --- |"]
    for key, label in (("static", "start posture, extra coordinate held (augmented J)"),
                       ("static_optimized", "posture found by the pd-error search (augmented J)"),
                       ("static_nullspace", "start posture, self-motion held in the nullspace")):
        if key in r:
            st = r[key]
            out.append(f"| {label} | {_pct(st['with_decoupler']['error_vs_desired'])} "
                       f"| {_pct(st['without_decoupler']['error_vs_desired'])} | {_pct(_pd_only(st))} |")
    out.append("")
    return out
