"""The command line's shared flags: bus, system, impairments, scheduling; and the configuration they resolve to."""

from __future__ import annotations

import argparse
import logging
import math
from pathlib import Path
from typing import Any

from dicontrol.bus.zenoh_bus import DEFAULT_ENDPOINT, BusOptions
from dicontrol.config.environment import default_arm, environment_default
from dicontrol.config.pd_loop_choice import AUTO, choose_pd_loop, usable_cores
from dicontrol.config.system_config import MODES, PD_LOOPS, PEER_HOLDS, REDUNDANCY, SystemConfig, default_of
from dicontrol.model.robots import CHAINS, ROBOTS
from dicontrol.model.surfaces import DEFAULT_FRICTION

log = logging.getLogger("dic")


def floats(text: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}") from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"values must be finite, got {text!r}")
    return values


def add_bus(p: argparse.ArgumentParser, listen: bool = False) -> None:
    p.add_argument(
        "--connect",
        action="append",
        metavar="ENDPOINT",
        help=f"router endpoint to connect to (default: $DIC_CONNECT, comma-separated, or {DEFAULT_ENDPOINT})",
    )
    if listen:
        p.add_argument("--listen", action="append", metavar="ENDPOINT", help="endpoint to listen on")
        p.add_argument(
            "--peer",
            action="store_true",
            help="Zenoh peer mode: talk directly over the --connect/--listen links as well as "
            "through the router (dic up uses it for the plant-agent hot path)",
        )
    add_arm(p)
    add_zenoh_config(p)


def add_arm(p: argparse.ArgumentParser) -> None:
    """--arm, the one declaration of it: which arm's keys (dic/<arm>/...) a command uses."""
    p.add_argument(
        "--arm",
        default=default_arm(),
        help=f"arm id: keys live under dic/<arm>/ (default: $DIC_ARM or {default_of('arm')})",
    )


def add_scheduling(p: argparse.ArgumentParser, up: bool = False) -> None:
    from dicontrol.runtime.scheduling import parse_cpus

    p.add_argument(
        "--rt-priority",
        type=int,
        metavar="N",
        help="SCHED_FIFO priority 1..99 (where the OS allows; said so where not)"
        + ("; the plant gets N, the agents N-1" if up else "")
        + ". Without it the agents run as SCHED_BATCH and the plant with a 1 ns timer slack "
        "(DIC_SCHED=normal: neither)",
    )
    p.add_argument(
        "--cpus",
        type=parse_cpus,
        metavar="LIST",
        help="CPU affinity, e.g. 0,1 or 1" + (" (every plant and agent process)" if up else ""),
    )


def add_zenoh_config(p: argparse.ArgumentParser) -> None:
    env = environment_default("zenoh_config")
    p.add_argument(
        "--zenoh-config",
        type=Path,
        metavar="FILE",
        default=Path(env) if env else None,
        help="a standard Zenoh configuration file (JSON5) to start from: endpoints, TLS, access "
        "control; --connect/--listen given as well are applied on top (default: "
        "$DIC_ZENOH_CONFIG)",
    )


def bus_options(args: argparse.Namespace) -> BusOptions:
    config_file = getattr(args, "zenoh_config", None)
    from_env = environment_default("connect")
    connect = tuple(
        args.connect
        or ([e.strip() for e in from_env.split(",") if e.strip()] if from_env else [])
        or ([] if config_file is not None else [DEFAULT_ENDPOINT])
    )
    return BusOptions(
        connect=connect,
        listen=tuple(getattr(args, "listen", None) or []),
        mode="peer" if getattr(args, "peer", False) else "client",
        config_file=config_file,
    )


def _default(name: str) -> str:
    """A SystemConfig field's default as the help text shows it (a rate, a time, a ratio: its own unit)."""
    return f"{default_of(name):g}"


def add_system(
    p: argparse.ArgumentParser,
    duration: bool = True,
    robot_required: bool = True,
    robot: bool = True,
    mode_default: str | None = None,
    seed_help: str | None = None,
) -> None:
    """The system options, each defaulting to "not given" (SystemConfig's own default then applies, and the help
    says which it is). ``robot``: declare --robot (the orchestrator declares its own); ``mode_default`` a
    command's own default mode (a soak runs in real time); ``seed_help`` what else the seed draws."""
    if robot:
        p.add_argument(
            "--robot",
            required=robot_required,
            help=f"one of: {', '.join(sorted(ROBOTS))}, {CHAINS}; or an arm's settings file FILE.yaml "
            f"(dic import-model)",
        )
    p.add_argument("--stiffness", type=floats, help="diagonal K_x in task order, SI (N/m, N m/rad)")
    p.add_argument(
        "--damping",
        type=floats,
        help="diagonal B_x in task order (default: critical; the synthetic chains' lower ratio)",
    )
    p.add_argument("--q0", type=floats, help="start posture and equilibrium, rad")
    p.add_argument(
        "--inertia",
        type=floats,
        help="inertia shaping: added task mass M_x in task order, kg or kg m^2 (tip feels D + M_x)",
    )
    p.add_argument("--q-start", type=floats, help="posture the arm starts in, rad (default: q0)")
    p.add_argument("--no-decoupler", action="store_true", help="PD only: no off-diagonal terms")
    p.add_argument(
        "--stiffness-correction",
        action="store_true",
        help="orchestrator moves the equilibrium by eq. 41 each schedule (large displacements)",
    )
    p.add_argument(
        "--peer-hold",
        choices=PEER_HOLDS,
        help="decoupler between refreshes: zero holds peers' samples (the paper); first carries their "
        "angles forward with their velocity; second also their velocities with their acceleration "
        f"(default {default_of('peer_hold')})",
    )
    p.add_argument(
        "--redundancy",
        choices=REDUNDANCY,
        help="redundant arms: control the extra task coordinate like the others (augmented) or drop it "
        "and hold the self-motion in the nullspace with its gains "
        f"(default {default_of('redundancy')})",
    )
    mode = mode_default or default_of("mode")
    if mode_default is not None:
        p.set_defaults(mode=mode_default)
    p.add_argument(
        "--mode",
        choices=MODES,
        help="lockstep: the plant waits for every command (reproducible bit for bit); realtime: the "
        f"plant steps on the wall clock at the control rate and never waits (default {mode})",
    )
    p.add_argument(
        "--pd-loop",
        choices=(AUTO, *PD_LOOPS),
        help="where each joint's PD and torque loops run: agent (its agent's process, every control "
        "step) or drive (the joint's drive in the plant, as the paper's analog PD; the agent sends "
        "set-point, gains and feed-forward at the decoupler rate); auto (default): agent in lockstep, and in "
        "real time agent only where the usable cores give one to every agent and the plant, else drive",
    )
    p.add_argument(
        "--drive-lead",
        type=int,
        metavar="STEPS",
        help="with --pd-loop drive: control steps from the sensing a drive command is computed from to "
        "the step it applies at, 1 to a decoupler period (default: a whole period, the most time "
        "to arrive in real time; fewer: fresher data in the decoupler)",
    )
    p.add_argument(
        "--impair",
        action="append",
        default=[],
        metavar="LINK[:SELECTOR]:FIELD=VALUE,...",
        help="impair a link (repeatable): links sense, cmd, angle, gains, wrench, state; selector "
        "a joint (sense/cmd/gains) or SRC->DST (angle), * for all; fields delay, jitter (us/ms/s), "
        "dist (uniform|normal), loss (%%), burst (mean length, messages), dup (%%), reorder (yes|no). "
        "E.g. angle:delay=20ms,jitter=5ms  angle:2->0:loss=5%%  sense:*:loss=1%%,burst=5",
    )
    p.add_argument(
        "--impair-file",
        type=Path,
        metavar="FILE",
        help="impairments from a YAML or JSON file: a list of maps with link, selector and fields "
        "(applied before any --impair)",
    )
    p.add_argument(
        "--estimate-rate",
        type=float,
        metavar="HZ",
        help="rate of the wrench estimate from the joints' torque sensors, a divisor of the decoupler "
        f"rate (default {_default('estimate_rate_hz')}; 0: none)",
    )
    p.add_argument(
        "--environment",
        action="append",
        default=[],
        metavar="KIND:FIELD=VALUE,...",
        help="a surface the arm can touch (repeatable): wall:normal=-x,offset=0.52 is the plane x = 0.52 m "
        "facing -x (solid where x > 0.52; normal one of +-x, +-y, +-z); table:height=H is the plane "
        "z = H facing up; box:x=,y=,z=,sx=,sy=,sz= a box (centre and edges, m). Each takes "
        "stiffness (N/m; omitted: rigid), damping (N s/m, default 0), friction (default "
        f"{DEFAULT_FRICTION:g}). E.g. "
        "wall:normal=-x,offset=0.52,stiffness=20000,damping=50,friction=0.3",
    )
    p.add_argument(
        "--tip-radius",
        type=float,
        metavar="M",
        help=f"radius of the sphere at the end effector that touches the surfaces, m (default "
        f"{_default('tip_radius_m')})",
    )
    p.add_argument(
        "--seed",
        type=int,
        help=(seed_help or "seed of the impairments' random draws") + f" (default {default_of('seed')})",
    )
    p.add_argument("--rate", type=float, help=f"control rate, Hz (default {_default('rate_hz')})")
    p.add_argument("--physics-rate", type=float, help=f"physics rate, Hz (default {_default('physics_rate_hz')})")
    p.add_argument("--decoupler-rate", type=float, help=f"decoupler rate, Hz (default {_default('decoupler_rate_hz')})")
    p.add_argument(
        "--schedule-rate", type=float, help=f"gain scheduling rate, Hz (default {_default('schedule_rate_hz')})"
    )
    p.add_argument(
        "--torque-rate-limit",
        type=float,
        metavar="NM_PER_S",
        help="largest rate of change of each agent's desired torque, N m/s (default "
        f"{_default('torque_rate_limit_nm_per_s')}: franka_ros's 1 N m per 1 ms step; 0: none)",
    )
    p.add_argument(
        "--set-filter",
        type=float,
        metavar="A",
        help="dic set changes are reached by a first-order filter moving A of the way per control "
        f"step (default {_default('set_filter_per_step')}, franka_ros's example at 1 kHz; 1: at once)",
    )
    p.add_argument(
        "--velocity-limit-scale",
        type=float,
        metavar="S",
        help="each joint's velocity limit is the robot's times S; beyond it the plant stops the "
        f"arm with its brakes (default {_default('velocity_limit_scale')}; 0: no limit)",
    )
    p.add_argument(
        "--peer-timeout",
        type=float,
        metavar="S",
        help="a peer agent whose newest angle is older than S seconds (or whose liveliness token "
        "vanished) is lost: each agent drops its decoupler terms until fresh data (default "
        f"{_default('peer_timeout_s')})",
    )
    p.add_argument(
        "--cmd-timeout",
        type=float,
        metavar="S",
        help="a joint without a fresh command for S seconds makes the plant brake every joint until "
        f"the commands flow again (default {_default('cmd_timeout_s')}; 0: never)",
    )
    p.add_argument(
        "--brake-release",
        type=float,
        metavar="S",
        help=f"the commands must flow this long before such brakes are released (default "
        f"{_default('brake_release_s')})",
    )
    if duration:
        p.add_argument("--duration", type=float, help="simulation seconds to run (default: until stopped)")


GIVEN = {  # option dest -> SystemConfig field, passed on only when given (SystemConfig's default otherwise)
    "peer_hold": "peer_hold",
    "redundancy": "redundancy",
    "mode": "mode",
    "pd_loop": "pd_loop",
    "seed": "seed",
    "rate": "rate_hz",
    "physics_rate": "physics_rate_hz",
    "decoupler_rate": "decoupler_rate_hz",
    "schedule_rate": "schedule_rate_hz",
    "set_filter": "set_filter_per_step",
    "drive_lead": "drive_lead_steps",
    "peer_timeout": "peer_timeout_s",
    "brake_release": "brake_release_s",
    "tip_radius": "tip_radius_m",
}
OFF_AT_ZERO = {  # likewise, 0 turning the limit off
    "torque_rate_limit": "torque_rate_limit_nm_per_s",
    "velocity_limit_scale": "velocity_limit_scale",
    "cmd_timeout": "cmd_timeout_s",
    "estimate_rate": "estimate_rate_hz",
}


def config_from_args(args: argparse.Namespace, **extra: Any) -> SystemConfig:
    """The system the command line asks for; ``--pd-loop auto`` (or none given) chosen here and logged."""
    cfg = _config(args, **extra)
    if getattr(args, "pd_loop", None) in (None, AUTO) and "pd_loop" not in extra:
        split, why = choose_pd_loop(cfg.mode, len(cfg.q0), usable_cores())
        log.info("--pd-loop auto: %s (%s)", split, why)
        if split != cfg.pd_loop:
            cfg = _config(args, **extra, pd_loop=split)
    return cfg


def _config(args: argparse.Namespace, **extra: Any) -> SystemConfig:
    from orchestrator.resolve import resolve_config

    return resolve_config(
        args.robot,
        stiffness=args.stiffness,
        damping=args.damping,
        q0=args.q0,
        arm=args.arm,
        q_start=args.q_start,
        decoupler=not args.no_decoupler,
        duration_s=getattr(args, "duration", None),
        stiffness_correction=args.stiffness_correction,
        inertia=args.inertia,
        impairments=impairments_from_args(args),
        environment=tuple(getattr(args, "environment", None) or ()),
        **_given(args),
        **_limits(args),
        **extra,
    )


def _given(args: argparse.Namespace) -> dict[str, Any]:
    """The system options given on the command line, as SystemConfig fields (``--pd-loop auto`` is not one: it is
    chosen in config_from_args)."""
    return {
        field: getattr(args, dest)
        for dest, field in GIVEN.items()
        if getattr(args, dest, None) is not None and not (dest == "pd_loop" and getattr(args, dest) == AUTO)
    }


def _limits(args: argparse.Namespace) -> dict[str, Any]:
    """The limits given on the command line that 0 turns off; absent ones keep the defaults."""
    return {
        field: None if getattr(args, dest) == 0 else getattr(args, dest)
        for dest, field in OFF_AT_ZERO.items()
        if getattr(args, dest, None) is not None
    }


def impairments_from_args(args: argparse.Namespace) -> tuple[dict[str, Any], ...]:
    from dicontrol.config.impairments import parse_rule, parse_rules_file

    rules = list(parse_rules_file(args.impair_file)) if args.impair_file is not None else []
    rules += [parse_rule(spec) for spec in args.impair]
    return tuple(r.to_dict() for r in rules)


# --- commands ------------------------------------------------------------------------
