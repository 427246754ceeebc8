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
from dicontrol.config.system_config import default_of
from dicontrol.experiments.catalogue import EXPERIMENTS
from dicontrol.options.system_options import config_from_args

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
        cfg = config_from_args(args)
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

    if args.sweep:
        return _bench_sweep(args)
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
    result = run_fuzz(cfg, args.out, args.messages, cfg.seed)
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


def cmd_optimize_posture(args: argparse.Namespace) -> int:
    import numpy as np

    from dicontrol.model.arm_model import ArmModel
    from dicontrol.model.robots import get_robot
    from orchestrator.posture import optimize_posture

    cfg = config_from_args(args)
    spec = get_robot(cfg.robot)
    if not args.max_condition > 1.0:
        raise DicError(f"--max-condition must be > 1, got {args.max_condition:g}")
    for flag, given in (
        ("--redundancy nullspace", cfg.redundancy != "augmented"),
        ("--inertia", cfg.inertia),
        ("--peer-hold", cfg.peer_hold != "zero"),
        ("--no-decoupler", not cfg.decoupler),
    ):
        if given:
            raise DicError(f"{flag} does not apply to optimize-posture: it searches postures of the augmented task")
    choice = optimize_posture(
        ArmModel(spec), np.array(cfg.q0), cfg.stiffness, objective=args.objective, max_condition=args.max_condition
    )
    extra = spec.extra or "extra"
    out = {
        "robot": cfg.robot,
        "stiffness": list(cfg.stiffness),
        "free_coordinate": extra,
        "objective": args.objective,
        "before": {
            "q": choice.q_before.tolist(),
            extra: choice.extra_before,
            "coupling_index": choice.coupling_before,
            "pd_only_error": choice.pd_error_before,
        },
        "after": {
            "q": choice.q_after.tolist(),
            extra: choice.extra_after,
            "coupling_index": choice.coupling_after,
            "pd_only_error": choice.pd_error_after,
        },
    }
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"{cfg.robot}: end effector held, {extra} free, minimizing {args.objective}")
        for name, q, x, c, e in (
            ("before", choice.q_before, choice.extra_before, choice.coupling_before, choice.pd_error_before),
            ("after", choice.q_after, choice.extra_after, choice.coupling_after, choice.pd_error_after),
        ):
            print(
                f"  {name:6s} q = {np.round(q, 4).tolist()} ({extra} = {x:.4f}): coupling index {c:.3f}, "
                f"PD-only stiffness error {100 * e:.1f} %"
            )
        print(
            f"  measure it: dic experiment static-stiffness --robot {cfg.robot} --q0 "
            f"{','.join(f'{v:.4f}' for v in choice.q_after)}"
        )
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
