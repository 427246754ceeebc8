"""The `dic` command line: launch, run single parts, steer, measure (commands in part_commands.py and
experiment_commands.py; the options themselves in dicontrol.options)."""

from __future__ import annotations

import functools
import sys
from collections.abc import Sequence
from pathlib import Path

from dicontrol.bus.zenoh_bus import DEFAULT_ENDPOINT
from dicontrol.cli.deploy_commands import DEFAULT_IMAGE, cmd_manifests
from dicontrol.cli.experiment_commands import (
    cmd_bench,
    cmd_experiment,
    cmd_fuzz,
    cmd_optimize_posture,
    cmd_report,
    cmd_soak,
)
from dicontrol.cli.model_commands import IMPORT_HELP, add_import_model
from dicontrol.cli.part_commands import (
    cmd_agent,
    cmd_certs,
    cmd_orchestrator,
    cmd_plant,
    cmd_plot,
    cmd_record,
    cmd_robots,
    cmd_ros2_bridge,
    cmd_router,
    cmd_set,
    cmd_status,
    cmd_up,
)
from dicontrol.cli.study_commands import add_study
from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import (
    BENCH_STEPS,
    CERTS_DIR,
    FUZZ_MESSAGES,
    LIVE_PORT,
    MAX_CONDITION,
    REPORT_OUT,
    REPORT_VERIFIED,
    ROS_DOMAIN,
    ROUTER_PORT,
    SOAK_MINUTES,
    SOAK_SAMPLE_S,
    STATUS_INTERVAL_S,
    SWEEP_CHAIN_SIZES,
    SWEEP_REPEATS,
)
from dicontrol.launch.supervisor import MAX_RESTARTS
from dicontrol.model.robots import CHAINS, REPORT_ROBOTS, ROBOTS
from dicontrol.options.command_parser import CommandParser
from dicontrol.options.experiment_options import add_experiment_parsers
from dicontrol.options.options_file import with_options_file
from dicontrol.options.system_options import add_arm, add_bus, add_scheduling, add_system, add_zenoh_config, floats
from dicontrol.runtime.lifecycle import setup_logging


def build_parser_and_commands() -> tuple[CommandParser, dict[str, CommandParser]]:
    """The `dic` command line, and every command's own parser by its full name."""
    parser = CommandParser(prog="dic", description="Decentralized impedance control over Zenoh.")
    parser.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=CommandParser)

    p = sub.add_parser("robots", help="list the robots (the catalogue, or the arms of settings files)")
    p.add_argument(
        "files",
        nargs="*",
        metavar="NAME",
        help="arms to show instead of the whole catalogue: catalogue "
        "names, chainN, or settings files FILE.yaml (dic "
        "import-model)",
    )
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_robots)

    add_import_model(sub.add_parser("import-model", help=IMPORT_HELP))

    p = sub.add_parser("up", help="start router, orchestrator, plant and one agent per joint")
    add_system(p)
    p.add_argument(
        "--listen", action="append", metavar="ENDPOINT", help=f"router endpoint (default {DEFAULT_ENDPOINT})"
    )
    add_arm(p)
    p.add_argument(
        "--record",
        type=Path,
        metavar="FILE",
        help="FILE.mcap: every channel (joint states, tip pose, wrench, commands, gain rows, statistics, "
        "log lines) for Foxglove and `dic plot`; FILE.npy: the plant's k, q, dq, tau per step",
    )
    p.add_argument(
        "--live",
        type=int,
        nargs="?",
        const=LIVE_PORT,
        metavar="PORT",
        help=f"serve the same channels live on Foxglove's WebSocket at 127.0.0.1:PORT (default {LIVE_PORT})",
    )
    p.add_argument(
        "--via-router",
        action="store_true",
        help="send the per-step plant-agent traffic through the router too (slower; by default "
        "plant and agents are Zenoh peers with direct links)",
    )
    p.add_argument(
        "--stats-json", type=Path, metavar="FILE", help="write every part's final statistics to FILE when the run ends"
    )
    p.add_argument(
        "--restart",
        action="store_true",
        help="start an agent, the orchestrator, the plant or the router again when it dies, as a "
        f"supervisor would (at most {MAX_RESTARTS} times each; a new plant resumes where the agents "
        "are, "
        "braked until their commands come); without it everything stops and the part that "
        "died is named",
    )
    p.add_argument(
        "--secure",
        action="store_true",
        help="the secure profile: TLS with mutual authentication, a user and password per part, "
        "and the router's access rules (only agent i may command joint i...); every link goes "
        "through the router. Uses --certs DIR, made there first if it is not",
    )
    p.add_argument(
        "--certs",
        type=Path,
        default=Path(CERTS_DIR),
        metavar="DIR",
        help=f"the secure profile's folder (`dic certs --out DIR`; default ./{CERTS_DIR})",
    )
    add_scheduling(p, up=True)
    p.add_argument(
        "--ros2", action="store_true", help="also run the ROS 2 bridge on the arm (dic ros2-bridge; docs/ros2.md)"
    )
    p.add_argument(
        "--ros2-domain",
        type=int,
        default=ROS_DOMAIN,
        metavar="D",
        help=f"with --ros2: the ROS domain id (default {ROS_DOMAIN})",
    )
    p.set_defaults(func=cmd_up)

    p = sub.add_parser(
        "record", help="record a running arm into an MCAP file (until its plant finishes, --duration, or Ctrl-C)"
    )
    p.add_argument("--out", type=Path, required=True, metavar="FILE.mcap")
    p.add_argument("--duration", type=float, metavar="S", help="wall seconds to record at most")
    p.add_argument(
        "--live",
        type=int,
        nargs="?",
        const=LIVE_PORT,
        metavar="PORT",
        help=f"also serve the channels live on Foxglove's WebSocket at 127.0.0.1:PORT (default {LIVE_PORT})",
    )
    add_bus(p)
    p.set_defaults(func=cmd_record)

    p = sub.add_parser(
        "ros2-bridge",
        help="show a running arm to ROS 2 over rmw_zenoh: joint states, tf, the end "
        "effector's pose; take wrenches (until --duration or Ctrl-C)",
    )
    p.add_argument(
        "--domain", type=int, default=ROS_DOMAIN, help=f"ROS domain id (default {ROS_DOMAIN}, ROS_DOMAIN_ID's default)"
    )
    p.add_argument("--namespace", default="/", help="ROS namespace of the node and its topics (default /)")
    p.add_argument("--duration", type=float, metavar="S", help="wall seconds to run at most")
    add_bus(p)
    p.set_defaults(func=cmd_ros2_bridge)

    p = sub.add_parser("plot", help="the standard figures of an MCAP recording")
    p.add_argument("recording", type=Path, metavar="FILE.mcap")
    p.add_argument("--out", type=Path, metavar="DIR", help="where the PNGs go (default: beside the recording)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser(
        "certs",
        help="make the secure profile: a CA, a certificate, password and Zenoh "
        "configuration per role, and the router's access rules",
    )
    p.add_argument("--out", type=Path, required=True, metavar="DIR")
    p.add_argument(
        "--host",
        action="append",
        metavar="NAME_OR_IP",
        help="a host name or address the parts are reached at (repeatable; default 127.0.0.1 and "
        "localhost); every certificate is valid for all of them",
    )
    p.add_argument("--force", action="store_true", help="replace a profile already in DIR")
    p.add_argument(
        "--owner",
        metavar="UID[:GID]",
        help="hand the roles' files to this user (the image's parts run as 10001: "
        "`--owner 10001` for `dic manifests --secure`); ca.key stays yours",
    )
    p.set_defaults(func=cmd_certs)

    p = sub.add_parser("router", help="run a Zenoh router")
    p.add_argument("--listen", action="append", metavar="ENDPOINT")
    add_zenoh_config(p)
    p.set_defaults(func=cmd_router)

    p = sub.add_parser("plant", help="run the simulated arm")
    add_bus(p, listen=True)
    p.add_argument("--record", type=Path, help="write k, q, dq, tau per step to this .npy file")
    add_scheduling(p)
    p.set_defaults(func=cmd_plant)

    p = sub.add_parser("agent", help="run the agent of one joint")
    add_bus(p, listen=True)
    p.add_argument("--joint", type=int, required=True, help="joint index, from 0")
    add_scheduling(p)
    p.set_defaults(func=cmd_agent)

    p = sub.add_parser("orchestrator", help="serve the configuration and schedule the gains")
    add_bus(p, listen=True)
    p.add_argument(
        "--robot", help=f"one of: {', '.join(sorted(ROBOTS))}, {CHAINS}; or an arm's settings file FILE.yaml"
    )
    p.add_argument("--config-json", help="a resolved configuration (as `dic up` passes it)")
    p.add_argument(
        "--config",
        type=Path,
        metavar="FILE",
        help="the arm's options from a YAML or JSON file (a mounted file, a Kubernetes ConfigMap): "
        "keys are this command's long options (robot: planar3r, stiffness: [400, 250, 15], "
        "impair: [...]); a flag given as well wins, a repeatable one (--impair) adds to the "
        "file's",
    )
    add_system(p, robot=False)
    p.set_defaults(func=cmd_orchestrator)

    p = sub.add_parser("manifests", help="write the compose file and Kubernetes manifests of an arm")
    p.add_argument(
        "--config",
        type=Path,
        required=True,
        metavar="FILE",
        help="the arm's options file, as `dic orchestrator --config` reads it (robot: ..., ...)",
    )
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        metavar="DIR",
        help="writes DIR/compose.yaml, DIR/kube/system.yaml (ConfigMap), DIR/kube/arm.yaml and, "
        "when FILE is elsewhere, a copy of it as DIR/system.yaml",
    )
    p.add_argument("--image", default=DEFAULT_IMAGE, help=f"the image every part runs (default {DEFAULT_IMAGE})")
    p.add_argument(
        "--port",
        type=int,
        default=ROUTER_PORT,
        help=f"the host port the router is published on (default {ROUTER_PORT})",
    )
    p.add_argument(
        "--secure",
        type=Path,
        metavar="CERTS",
        help="a secure profile from `dic certs --host router --host 127.0.0.1 --owner 10001`: the "
        "compose file then runs every part on TLS with its own role's files (mounted from "
        "CERTS at the same path); the Kubernetes files are not written",
    )
    p.add_argument(
        "--address",
        default="127.0.0.1",
        help="the host address the router is published on (default 127.0.0.1: this host's tools only; "
        "0.0.0.0 for other hosts, better with the secure profile)",
    )
    # The options file is checked as the orchestrator in a container will read it: with this parser.
    p.set_defaults(func=functools.partial(cmd_manifests, parser=parser))

    p = sub.add_parser("set", help="change stiffness, damping, equilibrium or decoupler of a running arm")
    add_bus(p)
    p.add_argument("--stiffness", type=floats)
    p.add_argument("--damping", type=floats)
    p.add_argument("--q0", type=floats, help="new equilibrium posture, rad")
    p.add_argument(
        "--pose",
        type=floats,
        action="append",
        metavar="X,Y,Z[,RX,RY,RZ]",
        help="new equilibrium of the end effector: position, m, world frame, and optionally orientation "
        "as a world-frame rotation vector, rad (without it the orientation stays); the orchestrator "
        "solves the posture (a redundant arm keeps its extra coordinate) or refuses with the reason. "
        "Repeat for a path of poses, one every --every seconds of simulation time",
    )
    p.add_argument(
        "--every",
        type=float,
        metavar="S",
        default=2.0,
        help="with several --pose: simulation seconds between them (default 2)",
    )
    p.add_argument("--decoupler", choices=["on", "off"])
    p.add_argument("--json", action="store_true", help="print the orchestrator's reply as JSON, one line per pose")
    p.set_defaults(func=cmd_set)

    p = sub.add_parser(
        "status", help="a live table of every part on the bus (liveliness, step, rates, late commands, rejections)"
    )
    add_bus(p)
    p.add_argument("--json", action="store_true", help="print every part's statistics once, as JSON")
    p.add_argument(
        "--interval",
        type=float,
        default=STATUS_INTERVAL_S,
        help=f"seconds between refreshes (default {STATUS_INTERVAL_S:g})",
    )
    p.add_argument("--count", type=int, help="stop after this many tables (default: until Ctrl-C)")
    p.set_defaults(func=cmd_status)

    esub = add_experiment_parsers(sub)
    for e in esub.choices.values():
        e.set_defaults(func=cmd_experiment)

    add_study(sub)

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
    p.add_argument("--out", type=Path, default=Path("out/fuzz"), help="output folder (fuzz.json, system.log)")
    p.set_defaults(func=cmd_fuzz)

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
    p.add_argument("--out", type=Path, default=Path("bench-sweep"), help="with --sweep: output folder")
    p.set_defaults(func=cmd_bench)
    # Every command's parser by its full name ("up", "experiment splits"), for docs/cli.md (cli_doc.py).
    parser.commands = {name: cmd for name, cmd in sub.choices.items()}
    parser.commands["experiment"].commands = dict(esub.choices)
    commands = {name: cmd for name, cmd in sub.choices.items() if name != "experiment"}
    commands.update({f"experiment {name}": cmd for name, cmd in esub.choices.items()})
    return parser, commands


def build_parser() -> CommandParser:
    """The `dic` command line."""
    return build_parser_and_commands()[0]


def main(argv: Sequence[str] | None = None) -> int:
    from dicontrol.common.exit_codes import REFUSED, STOPPED
    from dicontrol.runtime.lifecycle import Shutdown, install_signal_handlers

    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    if args.command == "orchestrator" and args.config is not None:
        try:
            args = with_options_file(parser, argv)
        except DicError as exc:
            print(f"dic {args.command}: error: {exc}", file=sys.stderr)
            return REFUSED
    part = args.command if args.command != "agent" else f"agent{args.joint}"
    setup_logging(part, args.log_level)
    if args.command in ("experiment", "bench", "report"):
        # SIGTERM/SIGINT unwind through the experiments' finally blocks, which stop every child.
        install_signal_handlers()
    try:
        return int(args.func(args))
    except Shutdown as exc:
        print(f"dic {args.command}: stopped by {exc}", file=sys.stderr)
        return STOPPED
    except DicError as exc:
        print(f"dic {args.command}: error: {exc}", file=sys.stderr)
        return REFUSED
    except ConnectionError as exc:
        print(f"dic {args.command}: error: {exc}", file=sys.stderr)
        return REFUSED


if __name__ == "__main__":
    sys.exit(main())
