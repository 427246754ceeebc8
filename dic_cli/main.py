"""The `dic` command line: launch, run single parts, steer, measure."""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from bus.zenoh_bus import DEFAULT_ENDPOINT, BusOptions
from dic_common.config import MODES, PEER_HOLDS, REDUNDANCY, SystemConfig
from dic_common.errors import DicError
from dic_common.lifecycle import setup_logging
from dic_common.robots import ROBOTS
from orchestrator.posture import MAX_CONDITION

log = logging.getLogger("dic")


def _floats(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"values must be finite, got {text!r}")
    return values


def _add_bus(p: argparse.ArgumentParser, listen: bool = False) -> None:
    p.add_argument("--connect", action="append", metavar="ENDPOINT",
                   help=f"router endpoint to connect to (default {DEFAULT_ENDPOINT})")
    if listen:
        p.add_argument("--listen", action="append", metavar="ENDPOINT", help="endpoint to listen on")
        p.add_argument("--peer", action="store_true",
                       help="Zenoh peer mode: talk directly over the --connect/--listen links as well as "
                            "through the router (dic up uses it for the plant-agent hot path)")
    p.add_argument("--arm", default="arm", help="arm id: keys live under dic/<arm>/ (default arm)")
    _add_zenoh_config(p)


def _add_scheduling(p: argparse.ArgumentParser, up: bool = False) -> None:
    from dic_common.scheduling import parse_cpus

    p.add_argument("--rt-priority", type=int, metavar="N",
                   help="SCHED_FIFO priority 1..99 (where the OS allows; said so where not)"
                        + ("; the plant gets N, the agents N-1" if up else ""))
    p.add_argument("--cpus", type=parse_cpus, metavar="LIST",
                   help="CPU affinity, e.g. 0,1 or 1" + (" (every plant and agent process)" if up else ""))


def _add_zenoh_config(p: argparse.ArgumentParser) -> None:
    p.add_argument("--zenoh-config", type=Path, metavar="FILE",
                   help="a standard Zenoh configuration file (JSON5) to start from: endpoints, TLS, access "
                        "control; --connect/--listen given as well are applied on top")


def _bus(args: argparse.Namespace) -> BusOptions:
    config_file = getattr(args, "zenoh_config", None)
    connect = tuple(args.connect or ([] if config_file is not None else [DEFAULT_ENDPOINT]))
    return BusOptions(connect=connect, listen=tuple(getattr(args, "listen", None) or []),
                      mode="peer" if getattr(args, "peer", False) else "client", config_file=config_file)


def _add_system(p: argparse.ArgumentParser, duration: bool = True) -> None:
    p.add_argument("--robot", required=True, help=f"one of: {', '.join(sorted(ROBOTS))}")
    p.add_argument("--stiffness", type=_floats, help="diagonal K_x in task order, SI (N/m, N m/rad)")
    p.add_argument("--damping", type=_floats, help="diagonal B_x in task order (default: critical)")
    p.add_argument("--q0", type=_floats, help="start posture and equilibrium, rad")
    p.add_argument("--inertia", type=_floats,
                   help="inertia shaping: added task mass M_x in task order, kg or kg m^2 (tip feels D + M_x)")
    p.add_argument("--q-start", type=_floats, help="posture the arm starts in, rad (default: q0)")
    p.add_argument("--no-decoupler", action="store_true", help="PD only: no off-diagonal terms")
    p.add_argument("--stiffness-correction", action="store_true",
                   help="orchestrator moves the equilibrium by eq. 41 each schedule (large displacements)")
    p.add_argument("--peer-hold", default="zero", choices=PEER_HOLDS,
                   help="decoupler between refreshes: zero holds peers' samples (the paper, default); first "
                        "carries their angles forward with their velocity; second also their velocities "
                        "with their acceleration")
    p.add_argument("--redundancy", default="augmented", choices=REDUNDANCY,
                   help="redundant arms: control the extra task coordinate like the others (augmented, "
                        "default) or drop it and hold the self-motion in the nullspace with its gains")
    p.add_argument("--mode", default="lockstep", choices=MODES,
                   help="lockstep: the plant waits for every command (reproducible bit for bit, default); "
                        "realtime: the plant steps on the wall clock at the control rate and never waits")
    p.add_argument("--impair", action="append", default=[], metavar="LINK[:SELECTOR]:FIELD=VALUE,...",
                   help="impair a link (repeatable): links sense, cmd, angle, gains, wrench, state; selector "
                        "a joint (sense/cmd/gains) or SRC->DST (angle), * for all; fields delay, jitter (us/ms/s), "
                        "dist (uniform|normal), loss (%%), burst (mean length, messages), dup (%%), reorder (yes|no). "
                        "E.g. angle:delay=20ms,jitter=5ms  angle:2->0:loss=5%%  sense:*:loss=1%%,burst=5")
    p.add_argument("--impair-file", type=Path, metavar="FILE",
                   help="impairments from a YAML or JSON file: a list of maps with link, selector and fields "
                        "(applied before any --impair)")
    p.add_argument("--seed", type=int, default=0, help="seed of the impairments' random draws (default 0)")
    p.add_argument("--rate", type=float, default=1000.0, help="control rate, Hz (default 1000)")
    p.add_argument("--physics-rate", type=float, default=2000.0, help="physics rate, Hz (default 2000)")
    p.add_argument("--decoupler-rate", type=float, default=100.0, help="decoupler rate, Hz (default 100)")
    p.add_argument("--schedule-rate", type=float, default=10.0, help="gain scheduling rate, Hz (default 10)")
    if duration:
        p.add_argument("--duration", type=float, help="simulation seconds to run (default: until stopped)")


def _config(args: argparse.Namespace, **extra: Any) -> SystemConfig:
    from orchestrator.resolve import resolve_config

    return resolve_config(
        args.robot, stiffness=args.stiffness, damping=args.damping, q0=args.q0, arm=args.arm, q_start=args.q_start,
        decoupler=not args.no_decoupler, mode=args.mode, rate_hz=args.rate, physics_rate_hz=args.physics_rate,
        decoupler_rate_hz=args.decoupler_rate, schedule_rate_hz=args.schedule_rate,
        duration_s=getattr(args, "duration", None), peer_hold=args.peer_hold,
        stiffness_correction=args.stiffness_correction, redundancy=args.redundancy, inertia=args.inertia,
        impairments=_impairments(args), seed=args.seed, **extra)


def _impairments(args: argparse.Namespace) -> tuple[dict[str, Any], ...]:
    from bus.impairments import parse_rule, parse_rules_file

    rules = list(parse_rules_file(args.impair_file)) if args.impair_file is not None else []
    rules += [parse_rule(spec) for spec in args.impair]
    return tuple(r.to_dict() for r in rules)


# --- commands ------------------------------------------------------------------------


def cmd_robots(args: argparse.Namespace) -> int:
    robots: list[dict[str, Any]] = [spec.to_json() for _, spec in sorted(ROBOTS.items())]
    if args.json:
        print(json.dumps({"robots": robots}, indent=2))
    else:
        for r in robots:
            extra = f", extra coordinate {r['extra']}" if r["extra"] else ""
            locked = f", locked {', '.join(map(str, r['locked_joints']))}" if r["locked_joints"] else ""
            print(f"{r['name']:10s} {r['joints']} joints, task {', '.join(map(str, r['task']))}{extra}{locked}  "
                  f"({r['model']})")
            if r["source"]:
                print(f"{'':10s} {r['source']}")
    return 0


def cmd_router(args: argparse.Namespace) -> int:
    from launching.router import main

    return main(tuple(args.listen or ([] if args.zenoh_config else [DEFAULT_ENDPOINT])), args.zenoh_config)


def cmd_plant(args: argparse.Namespace) -> int:
    from plant.process import main

    return main(_bus(args), args.arm, record=args.record, rt_priority=args.rt_priority, cpus=args.cpus)


def cmd_agent(args: argparse.Namespace) -> int:
    from joint_agent.process import main

    return main(_bus(args), args.arm, args.joint, rt_priority=args.rt_priority, cpus=args.cpus)


def cmd_orchestrator(args: argparse.Namespace) -> int:
    from orchestrator.process import main

    if args.config_json:
        try:
            data = json.loads(args.config_json)
        except json.JSONDecodeError as exc:
            raise DicError(f"--config-json is not valid JSON: {exc}") from None
        cfg = SystemConfig.from_dict(data)
    else:
        if not args.robot:
            raise DicError("dic orchestrator needs --robot (or --config-json)")
        cfg = _config(args)
    return main(_bus(args), cfg)


def cmd_up(args: argparse.Namespace) -> int:
    from dic_common.lifecycle import Shutdown, install_signal_handlers
    from launching.client import SystemClient
    from launching.launcher import launch
    from launching.run_summary import summarize

    cfg = _config(args)
    endpoint = (args.listen or [DEFAULT_ENDPOINT])[0]
    install_signal_handlers()
    system = launch(cfg, endpoint, record=args.record, direct=not args.via_router, rt_priority=args.rt_priority,
                    cpus=args.cpus)
    log.info("up: %s on %s, %d agents, %s%s; Ctrl-C stops", cfg.robot, endpoint, len(cfg.q0), cfg.mode,
             f", {len(cfg.impairments)} impairment rule(s), seed {cfg.seed}" if cfg.impairments else "")
    interrupted = False
    client: SystemClient | None = None
    try:
        client = SystemClient(BusOptions(connect=(endpoint,)), cfg.arm, len(cfg.q0))
        while True:
            time.sleep(0.2)
            exited = system.exited()
            if exited:
                break
    except Shutdown:
        interrupted = True
    exited = system.exited()
    finished = exited.get("plant") == 0 and not interrupted
    early = {n: c for n, c in exited.items() if c != 0 or (n != "plant")}
    codes = system.stop()
    if client is not None:
        stats = dict(client.final_stats)
        client.close()
        for line in summarize(stats):
            log.info("%s", line)
        if args.stats_json is not None:
            args.stats_json.write_text(json.dumps(stats, indent=2, sort_keys=True))
            log.info("statistics of %d parts in %s", len(stats), args.stats_json)
    bad = {n: c for n, c in codes.items() if c != 0}
    if early and not interrupted:
        log.error("parts exited on their own: %s; everything was stopped", early)
        return 1
    if bad:
        log.error("parts failed: %s", bad)
        return 1
    log.info("down: %s", "duration reached" if finished else "stopped")
    return 0


def cmd_set(args: argparse.Namespace) -> int:
    from launching.client import SystemClient

    request: dict[str, Any] = {}
    for name in ("stiffness", "damping", "q0"):
        if getattr(args, name) is not None:
            request[name] = list(getattr(args, name))
    if args.decoupler is not None:
        request["decoupler"] = args.decoupler == "on"
    if not request:
        raise DicError("dic set needs at least one of --stiffness, --damping, --q0, --decoupler")
    with SystemClient(_bus(args), args.arm) as client:
        reply = client.set(**request)
    print(json.dumps(reply))
    return 0


def cmd_status(args: argparse.Namespace) -> int:
    from dic_cli.status import run_status
    from launching.client import SystemClient

    if args.count is not None and args.count < 1:
        raise DicError(f"--count must be at least 1, got {args.count}")
    with SystemClient(_bus(args), args.arm) as client:
        return run_status(client, args.json, args.interval, args.count)


# Options an experiment sets itself, so a user's value would be ignored: refused instead.
_OVERRIDDEN = {
    "static-stiffness": {"no_decoupler": "it runs with and without the decoupler"},
    "path": {"no_decoupler": "it runs with and without the decoupler",
             "schedule_rate": "it reschedules at 50 Hz"},
    "decoupler-rate": {"decoupler_rate": "it sweeps --rates", "peer_hold": "it runs every hold"},
    "large-displacement": {"stiffness_correction": "it runs with and without the correction"},
}
_DEFAULTS = {"no_decoupler": False, "schedule_rate": 10.0, "decoupler_rate": 100.0, "peer_hold": "zero",
             "stiffness_correction": False}


def cmd_experiment(args: argparse.Namespace) -> int:
    for name, why in _OVERRIDDEN.get(args.experiment, {}).items():
        if getattr(args, name) != _DEFAULTS[name]:
            raise DicError(f"--{name.replace('_', '-')} does not apply to {args.experiment}: {why}")
    if args.redundancy != "augmented" and args.experiment != "static-stiffness":
        raise DicError(f"--redundancy {args.redundancy} applies to static-stiffness only: the theory of "
                       f"{args.experiment} is written for a square task Jacobian")
    cfg = _config(args)
    if args.experiment == "delay-margin":
        from experiments.delay_margin import run_delay_margin

        links = ("angle", "local") if args.link == "both" else (args.link,)
        results = {}
        for link in links:
            results[link] = run_delay_margin(cfg, Path(args.out) / link if len(links) > 1 else Path(args.out), link,
                                             max_delay_s=args.max_delay)
        summary = {link: {k: r[k] for k in ("predicted_margin_s", "measured_margin_s", "relative_difference")}
                   for link, r in results.items()}
        if len(links) > 1 and results["angle"]["measured_margin_s"] and results["local"]["measured_margin_s"]:
            summary["angle_over_local"] = results["angle"]["measured_margin_s"] / results["local"]["measured_margin_s"]
        print(json.dumps(summary, indent=2))
        return 0  # a sweep reports; its acceptance is in the numbers
    if args.experiment == "decoupler-rate":
        from experiments.decoupler_rate import run_decoupler_rate

        run_decoupler_rate(cfg, Path(args.out), rates_hz=args.rates, axis=args.axis)
        return 0  # a sweep has no pass/fail: it reports
    if args.experiment == "path":
        from experiments.path_following import run_path

        run_path(replace(cfg, path_amplitude_m=args.amplitude, path_period_s=args.period,
                         path_feedforward=not args.no_feedforward), Path(args.out), shape=args.shape)
        return 0
    if args.experiment == "large-displacement":
        from experiments.large_displacement import run_large_displacement

        run_large_displacement(cfg, Path(args.out), axis=args.axis)
        return 0
    from experiments.impaired import run_beside_unimpaired

    if args.experiment == "step-response":
        from experiments.step_response import run_step_response

        result = run_beside_unimpaired(run_step_response, cfg, Path(args.out), axis=args.axis)
    else:
        from experiments.static_stiffness import run_static_stiffness

        result = run_beside_unimpaired(run_static_stiffness, cfg, Path(args.out), coordinates=args.coordinates)
    return 0 if result["passed"] else 3


def cmd_bench(args: argparse.Namespace) -> int:
    from benchmark.bench import run_bench

    cfg = _config(args)
    result = run_bench(cfg, args.steps, args.json, direct=not args.via_router)
    print(json.dumps(result, indent=2))
    return 0


def cmd_optimize_posture(args: argparse.Namespace) -> int:
    import numpy as np

    from dic_common.arm_model import ArmModel
    from dic_common.robots import get_robot
    from orchestrator.posture import optimize_posture

    cfg = _config(args)
    spec = get_robot(cfg.robot)
    if not args.max_condition > 1.0:
        raise DicError(f"--max-condition must be > 1, got {args.max_condition:g}")
    for flag, given in (("--redundancy nullspace", cfg.redundancy != "augmented"), ("--inertia", cfg.inertia),
                        ("--peer-hold", cfg.peer_hold != "zero"), ("--no-decoupler", not cfg.decoupler)):
        if given:
            raise DicError(f"{flag} does not apply to optimize-posture: it searches postures of the augmented task")
    choice = optimize_posture(ArmModel(spec), np.array(cfg.q0), cfg.stiffness, objective=args.objective,
                              max_condition=args.max_condition)
    extra = spec.extra or "extra"
    out = {
        "robot": cfg.robot, "stiffness": list(cfg.stiffness), "free_coordinate": extra, "objective": args.objective,
        "before": {"q": choice.q_before.tolist(), extra: choice.extra_before, "coupling_index": choice.coupling_before,
                   "pd_only_error": choice.pd_error_before},
        "after": {"q": choice.q_after.tolist(), extra: choice.extra_after, "coupling_index": choice.coupling_after,
                  "pd_only_error": choice.pd_error_after},
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{cfg.robot}: end effector held, {extra} free, minimizing {args.objective}")
        for name, q, x, c, e in (("before", choice.q_before, choice.extra_before, choice.coupling_before,
                                  choice.pd_error_before),
                                 ("after", choice.q_after, choice.extra_after, choice.coupling_after,
                                  choice.pd_error_after)):
            print(f"  {name:6s} q = {np.round(q, 4).tolist()} ({extra} = {x:.4f}): coupling index {c:.3f}, "
                  f"PD-only stiffness error {100 * e:.1f} %")
        print(f"  measure it: dic experiment static-stiffness --robot {cfg.robot} --q0 "
              f"{','.join(f'{v:.4f}' for v in choice.q_after)}")
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from dic_common.robots import get_robot
    from experiments.report import run_report

    robots = [r.strip() for r in args.robots.split(",") if r.strip()]
    for r in robots:
        get_robot(r)  # an unknown name fails here, before anything is launched
    print(run_report(robots, Path(args.out), reuse=args.reuse))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="dic", description="Decentralized impedance control over Zenoh.")
    parser.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("robots", help="list the robots")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_robots)

    p = sub.add_parser("up", help="start router, orchestrator, plant and one agent per joint")
    _add_system(p)
    p.add_argument("--listen", action="append", metavar="ENDPOINT",
                   help=f"router endpoint (default {DEFAULT_ENDPOINT})")
    p.add_argument("--arm", default="arm")
    p.add_argument("--record", type=Path, help="plant writes k, q, dq, tau per step to this .npy file")
    p.add_argument("--via-router", action="store_true",
                   help="send the per-step plant-agent traffic through the router too (slower; by default "
                        "plant and agents are Zenoh peers with direct links)")
    p.add_argument("--stats-json", type=Path, metavar="FILE",
                   help="write every part's final statistics to FILE when the run ends")
    _add_scheduling(p, up=True)
    p.set_defaults(func=cmd_up)

    p = sub.add_parser("router", help="run a Zenoh router")
    p.add_argument("--listen", action="append", metavar="ENDPOINT")
    _add_zenoh_config(p)
    p.set_defaults(func=cmd_router)

    p = sub.add_parser("plant", help="run the simulated arm")
    _add_bus(p, listen=True)
    p.add_argument("--record", type=Path, help="write k, q, dq, tau per step to this .npy file")
    _add_scheduling(p)
    p.set_defaults(func=cmd_plant)

    p = sub.add_parser("agent", help="run the agent of one joint")
    _add_bus(p, listen=True)
    p.add_argument("--joint", type=int, required=True, help="joint index, from 0")
    _add_scheduling(p)
    p.set_defaults(func=cmd_agent)

    p = sub.add_parser("orchestrator", help="serve the configuration and schedule the gains")
    _add_bus(p, listen=True)
    p.add_argument("--robot", help=f"one of: {', '.join(sorted(ROBOTS))}")
    p.add_argument("--config-json", help="a resolved configuration (as `dic up` passes it)")
    for action in _system_actions():
        p._add_action(action)
    p.set_defaults(func=cmd_orchestrator)

    p = sub.add_parser("set", help="change stiffness, damping, equilibrium or decoupler of a running arm")
    _add_bus(p)
    p.add_argument("--stiffness", type=_floats)
    p.add_argument("--damping", type=_floats)
    p.add_argument("--q0", type=_floats, help="new equilibrium posture, rad")
    p.add_argument("--decoupler", choices=["on", "off"])
    p.set_defaults(func=cmd_set)

    p = sub.add_parser("status", help="a live table of every part on the bus (liveliness, step, rates, late "
                                      "commands, rejections)")
    _add_bus(p)
    p.add_argument("--json", action="store_true", help="print every part's statistics once, as JSON")
    p.add_argument("--interval", type=float, default=1.0, help="seconds between refreshes (default 1)")
    p.add_argument("--count", type=int, help="stop after this many tables (default: until Ctrl-C)")
    p.set_defaults(func=cmd_status)

    p = sub.add_parser("experiment", help="run an experiment on the distributed system")
    esub = p.add_subparsers(dest="experiment", required=True)
    def experiment(name: str, help_text: str, axis: bool = False) -> argparse.ArgumentParser:
        e = esub.add_parser(name, help=help_text)
        _add_system(e, duration=False)
        e.add_argument("--arm", default="arm")
        if axis:
            e.add_argument("--axis", default="x", help="task coordinate of the force (default x)")
        e.add_argument("--out", default=f"out/{name}", help=f"output directory (default out/{name})")
        e.set_defaults(func=cmd_experiment)
        return e

    e = experiment("static-stiffness", "effective stiffness with and without decoupler (figs. 4-5)")
    e.add_argument("--coordinates", type=lambda s: tuple(c.strip() for c in s.split(",") if c.strip()),
                   help="probe and fit only these task coordinates, comma-separated (default: all loadable)")
    experiment("step-response", "step force against the theory of eq. 24 (figs. 6-7)", axis=True)
    e = experiment("decoupler-rate", "step response against eq. 24 for several decoupler rates", axis=True)
    e.add_argument("--rates", type=_floats, default=(50.0, 100.0, 200.0, 500.0, 1000.0),
                   help="decoupler rates, Hz, comma-separated (each must divide --rate; default 50,100,200,500,1000)")
    e = experiment("path", "move the equilibrium along a line or circle; tracking and stiffness")
    e.add_argument("--shape", default="line", choices=["line", "circle"])
    e.add_argument("--amplitude", type=float, default=0.05, help="line length / circle radius, m (default 0.05)")
    e.add_argument("--period", type=float, default=4.0, help="duration of the path, s (default 4)")
    e.add_argument("--no-feedforward", action="store_true",
                   help="rows carry no equilibrium velocity (theta_dot_d = 0): the arm lags the path")
    experiment("large-displacement", "stiffness error against displacement, with/without eq. 41", axis=True)
    e = experiment("delay-margin", "smallest link delay that makes the arm unstable, measured and predicted")
    e.add_argument("--link", default="both", choices=["angle", "local", "both"],
                   help="angle: every peer link; local: each joint's own sense and cmd links; both (default)")
    e.add_argument("--max-delay", type=float, default=0.3, help="largest delay swept, s (default 0.3)")

    p = sub.add_parser("optimize-posture", help="use redundancy to find the posture with the least coupling")
    _add_system(p, duration=False)
    p.add_argument("--arm", default="arm")
    p.add_argument("--max-condition", type=float, default=MAX_CONDITION,
                   help=f"search only postures where cond(J) stays below this (default {MAX_CONDITION:g})")
    p.add_argument("--objective", default="pd-error", choices=["pd-error", "coupling"],
                   help="pd-error: least stiffness error without decoupler (default); coupling: the paper's "
                        "least off-diagonal K_theta")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_optimize_posture)

    p = sub.add_parser("report", help="run the paper's experiments and write a Markdown report")
    p.add_argument("--robots", default="planar3r,grla,panda", help="comma-separated (default planar3r,grla,panda)")
    p.add_argument("--out", default="out/report", help="output directory")
    p.add_argument("--reuse", action="store_true",
                   help="keep the results an earlier report left in --out for the same configuration "
                        "(finishes an interrupted report; they were measured with the code of that run)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("bench", help="measure the distributed lockstep loop rate")
    _add_system(p, duration=False)
    p.add_argument("--arm", default="arm")
    p.add_argument("--steps", type=int, default=5000)
    p.add_argument("--via-router", action="store_true", help="hot path through the router (as `dic up --via-router`)")
    p.add_argument("--json", type=Path, help="also write the result to this file")
    p.set_defaults(func=cmd_bench)
    return parser


def _system_actions() -> list[argparse.Action]:
    tmp = argparse.ArgumentParser(add_help=False)
    _add_system(tmp)
    return [a for a in tmp._actions if a.dest != "robot"]


def main(argv: Sequence[str] | None = None) -> int:
    from dic_common.lifecycle import Shutdown, install_signal_handlers

    parser = build_parser()
    args = parser.parse_args(argv)
    part = args.command if args.command != "agent" else f"agent{args.joint}"
    setup_logging(part, args.log_level)
    if args.command in ("experiment", "bench", "report"):
        # SIGTERM/SIGINT unwind through the experiments' finally blocks, which stop every child.
        install_signal_handlers()
    try:
        return int(args.func(args))
    except Shutdown as exc:
        print(f"dic {args.command}: stopped by {exc}", file=sys.stderr)
        return 130
    except DicError as exc:
        print(f"dic {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ConnectionError as exc:
        print(f"dic {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
