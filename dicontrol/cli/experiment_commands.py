"""`dic experiment ...`, `dic bench`, `dic optimize-posture` and `dic report`."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path
from typing import Any

from dicontrol.common.errors import DicError
from dicontrol.common.exit_codes import DONE, MISSED
from dicontrol.config.command_defaults import (
    BENCH_STEPS,
    COST_CURVE_JOINTS,
    COST_CURVE_S,
    FUZZ_MESSAGES,
    MAX_CONDITION,
    REPORT_OUT,
    REPORT_VERIFIED,
    SOAK_MINUTES,
    SOAK_SAMPLE_S,
    SWEEP_CHAIN_SIZES,
    SWEEP_REPEATS,
)
from dicontrol.config.system_config import default_of
from dicontrol.experiments.catalogue import EXPERIMENTS
from dicontrol.model.robots import REPORT_ROBOTS, ROBOTS
from dicontrol.options.command_parser import CommandParser
from dicontrol.options.experiment_options import add_experiment_parsers
from dicontrol.options.system_options import (
    add_arm,
    add_system,
    config_from_args,
)

_OVERRIDDEN = {
    "static-stiffness": {"no_decoupler": "it runs with and without the decoupler"},
    "path": {"no_decoupler": "it runs with and without the decoupler", "schedule_rate": "it reschedules at 50 Hz"},
    "decoupler-rate": {"decoupler_rate": "it sweeps --rates", "peer_hold": "it runs every hold"},
    "large-displacement": {"stiffness_correction": "it runs with and without the correction"},
    "realtime-hold": {"mode": "it runs in real time"},
}


def cmd_experiment(args: argparse.Namespace) -> int:
    from dicontrol.experiments.harness import in_process_runs

    if args.in_process and getattr(args, "connect", None):
        raise DicError("--in-process runs the parts here; --connect runs on an arm already running: give one")
    with in_process_runs() if args.in_process else contextlib.nullcontext():
        return _run_experiment(args)


def _run_experiment(args: argparse.Namespace) -> int:
    for name, why in _OVERRIDDEN.get(args.experiment, {}).items():
        if getattr(args, name) not in (None, False):  # given (options default to not given)
            raise DicError(f"--{name.replace('_', '-')} does not apply to {args.experiment}: {why}")
    if args.redundancy not in (None, default_of("redundancy")) and args.experiment != "static-stiffness":
        raise DicError(
            f"--redundancy {args.redundancy} applies to static-stiffness only: the theory of "
            f"{args.experiment} is written for a square task Jacobian"
        )
    attach = None
    if getattr(args, "connect", None):
        cfg, attach = _attach(args)
    elif args.robot is None:
        raise DicError(f"dic experiment {args.experiment} needs --robot R (or --connect to a running arm)")
    else:
        fixed = EXPERIMENTS[args.experiment].mode
        cfg = config_from_args(args, **({"mode": fixed} if fixed is not None and args.mode is None else {}))
    experiment = EXPERIMENTS[args.experiment]
    out = Path(args.out)
    result = experiment.run(cfg, out, vars(args), attach)
    print(result.summary())
    for line in experiment.notes(result, out):
        print(line, file=sys.stderr)
    return DONE if result.passed else MISSED


def _attach(args: argparse.Namespace) -> tuple[Any, Any]:
    """The running arm's configuration and how to reach it; refuses flags that would be silently ignored.
    Without --robot the running arm's robot is taken; with it, the two must agree."""
    from dataclasses import fields

    from dicontrol.bus.zenoh_bus import BusOptions
    from dicontrol.launch.client import running_config
    from orchestrator.resolve import resolve_config

    opts = BusOptions(connect=(args.connect,), config_file=args.zenoh_config)
    cfg = running_config(opts, args.arm, "experiment")
    if args.robot is None:
        args.robot = cfg.robot
    elif cfg.robot != args.robot:
        raise DicError(f"--robot {args.robot}, but the arm running at {args.connect} is a {cfg.robot}")
    defaults = resolve_config(args.robot, arm=args.arm)
    from_flags = config_from_args(args)
    given = [f.name for f in fields(defaults) if getattr(from_flags, f.name) != getattr(defaults, f.name)]
    if given:
        raise DicError(
            f"--connect runs on the arm as it is configured; these settings would be ignored: "
            f"{', '.join(given)} (start the arm with them instead)"
        )
    return cfg, opts


def cmd_bench(args: argparse.Namespace) -> int:
    from dicontrol.bench.bench import run_bench

    if args.sweep and args.cost_curve:
        raise DicError("--sweep and --cost-curve are two runs: choose one")
    if args.sweep:
        return _bench_sweep(args)
    if args.cost_curve:
        return _bench_cost_curve(args)
    if args.robot is None:
        raise DicError("dic bench needs --robot R (or --sweep)")
    cfg = config_from_args(args)
    if args.floor and (cfg.pd_loop != "agent" or cfg.mode != "lockstep"):
        raise DicError(
            "--floor compares a lockstep step of --pd-loop agent with the bare loop of its shape; "
            f"this run is {cfg.mode} with --pd-loop {cfg.pd_loop}"
        )
    result = run_bench(cfg, args.steps, args.json, direct=not args.via_router, hops=args.hops, floor=args.floor)
    if args.floor:
        print(
            f"bench: {result['steps_per_s']:,.0f} steps/s against the bare loop's {result['floor_steps_per_s']:,.0f}"
            f" ({result['floor_over_steps']:.2f}x the floor's step time)",
            file=sys.stderr,
        )
    if args.hops:
        from dicontrol.bench.hops import realtime_table, table

        print((realtime_table if cfg.mode == "realtime" else table)(result["hops"]), file=sys.stderr)
    print(json.dumps(result, indent=2))
    return 0


def _report(name: str, result: dict[str, Any], lines: list[str], wrote: str) -> int:
    """Print a pass/fail run's summary, say what it wrote; exit 0 only if every check passed."""
    for line in lines:
        print(line)
    print(f"{name}: wrote {wrote}", file=sys.stderr)
    return 0 if result["passed"] else MISSED


def cmd_fuzz(args: argparse.Namespace) -> int:
    from dicontrol.fuzz.campaign import run_fuzz, summary

    cfg = config_from_args(args)
    result = run_fuzz(cfg, args.out, args.messages, cfg.seed, secure=args.secure)
    return _report("fuzz", result, summary(result), str(args.out / "fuzz.json"))


def cmd_soak(args: argparse.Namespace) -> int:
    from dicontrol.experiments.soak import run_soak, summary

    cfg = config_from_args(args)
    result = run_soak(cfg, args.out, args.minutes, args.sample_s)
    return _report("soak", result, summary(result), f"{args.out / 'soak.json'} and soak.png")


def _bench_sweep(args: argparse.Namespace) -> int:
    import copy

    from dicontrol.bench.sweep import run_sweep, sweep_systems, table

    per_robot = [f for f in ("robot", "stiffness", "damping", "q0", "inertia", "q_start") if getattr(args, f)]
    if per_robot:
        raise DicError(
            f"--sweep runs its own systems; --{per_robot[0].replace('_', '-')} belongs to one robot "
            "(choose the systems with --systems)"
        )
    if args.repeats < 1:
        raise DicError(f"--repeats must be at least 1, got {args.repeats}")
    systems = [s.strip() for s in args.systems.split(",") if s.strip()] if args.systems else sweep_systems()

    def make_cfg(robot: str) -> Any:
        one = copy.copy(args)
        one.robot = robot
        return config_from_args(one)

    report = run_sweep(make_cfg, systems, args.steps, args.repeats, args.out, mode=args.mode or default_of("mode"))
    print(table(report))
    print(f"sweep: wrote {args.out / 'sweep.json'}, sweep.md and sweep.png", file=sys.stderr)
    return 0


def _bench_cost_curve(args: argparse.Namespace) -> int:
    import copy

    from dicontrol.bench.cost_curve import run_cost_curve, table

    per_robot = [f for f in ("robot", "stiffness", "damping", "q0", "inertia", "q_start", "mode") if getattr(args, f)]
    if per_robot:
        raise DicError(
            f"--cost-curve runs chains of --joints joints in real time and lockstep; "
            f"--{per_robot[0].replace('_', '-')} is not its to take"
        )
    try:
        joints = [int(v) for v in args.joints.split(",") if v.strip()]
    except ValueError:
        raise DicError(f"--joints takes numbers of joints, comma-separated, got {args.joints!r}") from None
    if args.seconds <= 0:
        raise DicError(f"--seconds must be positive, got {args.seconds:g}")

    if args.pd_loop not in (None, "auto", "drive"):
        raise DicError(f"--cost-curve measures the drive split; --pd-loop {args.pd_loop} is not its to take")

    def make_cfg(robot: str) -> Any:
        one = copy.copy(args)
        one.robot, one.pd_loop = robot, "drive"
        return config_from_args(one)

    report = run_cost_curve(make_cfg, joints, args.seconds, args.steps, args.out)
    print(table(report))
    print(f"cost curve: wrote {args.out / 'cost.json'}, cost.md and cost.png", file=sys.stderr)
    return 0


def cmd_optimize_posture(args: argparse.Namespace) -> int:
    from dicontrol.experiments.posture_search import search_posture

    found = search_posture(config_from_args(args), args.objective, args.max_condition)
    print(json.dumps(found.to_dict(), indent=2) if args.json else found.summary())
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from dicontrol.experiments.report import FULL, QUICK, run_report
    from dicontrol.model.robots import get_robot

    robots = [r.strip() for r in args.robots.split(",") if r.strip()]
    for r in robots:
        get_robot(r)  # an unknown name fails here, before anything is launched
    if args.jobs is not None and args.jobs < 1:
        raise DicError(f"--jobs must be at least 1, got {args.jobs}")
    if args.verify_distributed < 0:
        raise DicError(f"--verify-distributed must be 0 or more, got {args.verify_distributed}")
    outcome = run_report(
        robots,
        Path(args.out),
        reuse=args.reuse,
        jobs=args.jobs,
        cluster=args.cluster,
        verify_distributed=args.verify_distributed,
        size=QUICK if args.quick else FULL,
    )
    print(outcome.summary())
    if not outcome.passed:
        print("dic report: an experiment run over real processes did not give its in-process results", file=sys.stderr)
        return MISSED
    return 0


def add_experiment_parser(sub: Any, parser: CommandParser) -> Any:
    """Declare `dic experiment` and its experiments."""
    esub = add_experiment_parsers(sub)
    for e in esub.choices.values():
        e.set_defaults(func=cmd_experiment)
    return esub


def add_optimize_posture_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic optimize-posture`."""
    p = sub.add_parser("optimize-posture", help="use redundancy to find the posture with the least coupling")
    add_system(p, duration=False)
    add_arm(p)
    p.add_argument(
        "--max-condition",
        type=float,
        default=MAX_CONDITION,
        help=f"search only postures where cond(J) stays below this (default {MAX_CONDITION:g})",
    )
    p.add_argument(
        "--objective",
        default="pd-error",
        choices=["pd-error", "coupling"],
        help="pd-error: least stiffness error without decoupler (default); coupling: the paper's "
        "least off-diagonal K_theta",
    )
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_optimize_posture)


def add_report_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic report`."""
    p = sub.add_parser("report", help="run the paper's experiments and write a Markdown report")
    p.add_argument(
        "--robots", default=",".join(REPORT_ROBOTS), help=f"comma-separated (default {','.join(REPORT_ROBOTS)})"
    )
    p.add_argument("--out", default=REPORT_OUT, help=f"output directory (default {REPORT_OUT})")
    p.add_argument(
        "--reuse",
        action="store_true",
        help="keep the results an earlier report left in --out for the same configuration "
        "(finishes an interrupted report; they were measured with the code of that run)",
    )
    p.add_argument(
        "--jobs",
        type=int,
        metavar="N",
        help="worker processes of the local Dask cluster for the lockstep experiments (default: the cores "
        "this process may use)",
    )
    p.add_argument(
        "--cluster",
        metavar="ADDRESS",
        help="a running Dask scheduler, tcp://HOST:PORT, whose workers (sharing --out's folder) run the "
        "lockstep experiments instead (docs/studies.md)",
    )
    p.add_argument(
        "--verify-distributed",
        type=int,
        default=REPORT_VERIFIED,
        metavar="K",
        help="then run K of the lockstep experiments, drawn at random, again over real processes and "
        f"compare every result bit for bit; the report fails if one differs (default {REPORT_VERIFIED};"
        " 0: none)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="the same experiments with fewer probes and shorter runs (a few minutes for one arm): checks that "
        "the report runs; its numbers are not the report's, and its page says so",
    )
    p.set_defaults(func=cmd_report)


def add_fuzz_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic fuzz`."""
    p = sub.add_parser(
        "fuzz",
        help="send forged messages on every key of a launched arm and check that every part "
        "refused and counted them, applied none and stayed alive",
    )
    add_system(p, duration=False, seed_help="seed of the forged messages and of any impairments' draws")
    add_arm(p)
    p.add_argument(
        "--messages", type=int, default=FUZZ_MESSAGES, help=f"forged messages to send (default {FUZZ_MESSAGES:,})"
    )
    p.add_argument(
        "--secure",
        action="store_true",
        help="under the secure profile (made in OUT/certs): every message sent under each role's credentials, only "
        "the owner's reaching a part; then the viewer's 100 MB query and a second orchestrator and plant",
    )
    p.add_argument("--out", type=Path, default=Path("out/fuzz"), help="output folder (fuzz.json, system.log)")
    p.set_defaults(func=cmd_fuzz)


def add_soak_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic soak`."""
    p = sub.add_parser(
        "soak", help="run an arm for minutes (real time by default) and sample every part's memory: flat, or not"
    )
    add_system(p, duration=False, mode_default="realtime")  # a soak is about real time
    add_arm(p)
    p.add_argument("--minutes", type=float, default=SOAK_MINUTES, help=f"how long (default {SOAK_MINUTES:g})")
    p.add_argument(
        "--sample-s",
        type=float,
        default=SOAK_SAMPLE_S,
        help=f"seconds between memory samples (default {SOAK_SAMPLE_S:g})",
    )
    p.add_argument("--out", type=Path, default=Path("out/soak"), help="output folder (soak.json, soak.png)")
    p.set_defaults(func=cmd_soak)


def add_bench_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic bench`."""
    p = sub.add_parser("bench", help="measure the distributed loop rate (one system, or --sweep over many)")
    add_system(p, duration=False, robot_required=False)
    add_arm(p)
    p.add_argument("--steps", type=int, default=BENCH_STEPS, help=f"lockstep steps timed (default {BENCH_STEPS})")
    p.add_argument("--via-router", action="store_true", help="hot path through the router (as `dic up --via-router`)")
    p.add_argument("--json", type=Path, help="also write the result to this file")
    p.add_argument(
        "--floor",
        action="store_true",
        help="also run the bare Zenoh loop of the arm's shape (one process putting to N that answer "
        "at once: dicontrol/bench/floor.py) in the same run, and the ratio to it (--pd-loop agent)",
    )
    p.add_argument(
        "--hops",
        action="store_true",
        help="also time each hop of a step (plant publish, agent wake and compute, return) and "
        "print where a step's time goes",
    )
    p.add_argument(
        "--sweep",
        action="store_true",
        help="instead of --robot: every system of --systems, --repeats times each, alternating; "
        "writes sweep.json, sweep.md and sweep.png into --out",
    )
    p.add_argument(
        "--systems",
        default=None,
        metavar="LIST",
        help=f"with --sweep: comma-separated robots (default {','.join(ROBOTS)} and "
        f"{','.join(f'chain{n}' for n in SWEEP_CHAIN_SIZES)})",
    )
    p.add_argument(
        "--repeats", type=int, default=SWEEP_REPEATS, help=f"with --sweep: runs per system (default {SWEEP_REPEATS})"
    )
    p.add_argument(
        "--cost-curve",
        action="store_true",
        help="instead of --robot: the chains of --joints joints with the drives, each in real time for --seconds "
        "(CPU per agent per decoupler period, late share), beside the bare floor of the same all-to-all pattern, "
        "and in lockstep for --steps; the cost model fitted and checked on the points left out; writes cost.json, "
        "cost.md and cost.png into --out",
    )
    p.add_argument(
        "--joints",
        default=",".join(map(str, COST_CURVE_JOINTS)),
        metavar="LIST",
        help=f"with --cost-curve: numbers of joints (default {','.join(map(str, COST_CURVE_JOINTS))})",
    )
    p.add_argument(
        "--seconds",
        type=float,
        default=COST_CURVE_S,
        help=f"with --cost-curve: real time per point [s] (default {COST_CURVE_S:g})",
    )
    p.add_argument("--out", type=Path, default=Path("bench-sweep"), help="with --sweep or --cost-curve: output folder")
    p.set_defaults(func=cmd_bench)
