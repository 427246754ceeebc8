"""`dic robots`, the parts alone (`router`, `plant`, `agent`, `orchestrator`), `up`, `set` and `status`."""

from __future__ import annotations

import argparse
import json
import logging
import os
from pathlib import Path
from typing import Any

from dicontrol.bus.zenoh_bus import DEFAULT_ENDPOINT
from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import (
    CERTS_DIR,
    LIVE_PORT,
    ROS_DOMAIN,
    STATUS_INTERVAL_S,
)
from dicontrol.config.environment import default_arm
from dicontrol.config.system_config import SystemConfig
from dicontrol.launch.supervisor import MAX_RESTARTS
from dicontrol.model.robots import CHAINS, ROBOTS
from dicontrol.options.command_parser import CommandParser
from dicontrol.options.system_options import (
    add_arm,
    add_bus,
    add_scheduling,
    add_system,
    add_zenoh_config,
    bus_options,
    config_from_args,
    floats,
)

log = logging.getLogger("dic")


def cmd_robots(args: argparse.Namespace) -> int:
    from dicontrol.model.robots import get_robot

    # A name is a catalogue arm (or a synthetic chain) or an arm's settings file, as --robot takes it.
    specs = [get_robot(f) for f in args.files] if args.files else [spec for _, spec in sorted(ROBOTS.items())]
    robots: list[dict[str, Any]] = [spec.to_json() for spec in specs]
    if args.json:
        print(json.dumps({"robots": robots}, indent=2))
    else:
        for r in robots:
            extra = f", extra coordinate {r['extra']}" if r["extra"] else ""
            locked = f", locked {', '.join(map(str, r['locked_joints']))}" if r["locked_joints"] else ""
            print(
                f"{r['name']:10s} {r['joints']} joints, task {', '.join(map(str, r['task']))}{extra}{locked}  "
                f"({r['model']})"
            )
            if r["source"]:
                print(f"{'':10s} {r['source']}")
    return 0


def cmd_router(args: argparse.Namespace) -> int:
    from dicontrol.launch.router import main

    return main(tuple(args.listen or ([] if args.zenoh_config else [DEFAULT_ENDPOINT])), args.zenoh_config)


def cmd_plant(args: argparse.Namespace) -> int:
    from plant.process import main

    return main(bus_options(args), args.arm, record=args.record, rt_priority=args.rt_priority, cpus=args.cpus)


def cmd_agent(args: argparse.Namespace) -> int:
    from joint_agent.process import main

    return main(bus_options(args), args.arm, args.joint, rt_priority=args.rt_priority, cpus=args.cpus)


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
            raise DicError("dic orchestrator needs --robot (on the command line or in --config FILE), or --config-json")
        cfg = config_from_args(args)
    return main(bus_options(args), cfg)


def cmd_up(args: argparse.Namespace) -> int:
    from dicontrol.launch.up import UpOptions, run_up

    return run_up(
        config_from_args(args),
        UpOptions(
            endpoint=args.connect or (args.listen or [DEFAULT_ENDPOINT])[0],
            join=args.connect is not None,
            record=args.record,
            live=args.live,
            direct=not args.via_router,
            rt_priority=args.rt_priority,
            cpus=args.cpus,
            secure=args.certs if args.secure else None,
            restart=args.restart,
            stats_json=args.stats_json,
            ros2=args.ros2,
            ros2_domain=args.ros2_domain,
        ),
    )


def cmd_record(args: argparse.Namespace) -> int:
    """`dic record`: attach to a running arm and record it until its plant finishes, --duration, or Ctrl-C."""
    from dicontrol.launch.record import record_running_arm

    record_running_arm(bus_options(args), args.arm, args.out, args.live, args.duration)
    return 0


def cmd_ros2_bridge(args: argparse.Namespace) -> int:
    """`dic ros2-bridge`: the running arm as a ROS 2 node over rmw_zenoh, until --duration or Ctrl-C."""
    from dicontrol.ros2.bridge import run_bridge

    run_bridge(bus_options(args), args.arm, args.domain, args.namespace, args.duration)
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from dicontrol.recording.plot import plot_recording

    for path in plot_recording(args.recording, args.out):
        print(path)
    return 0


def cmd_certs(args: argparse.Namespace) -> int:
    from dicontrol.security.certificates import DEFAULT_HOSTS
    from dicontrol.security.profile import make_profile

    owner = None
    if args.owner is not None:  # checked before anything is written
        uid, _, gid = args.owner.partition(":")
        try:
            owner = int(uid), int(gid or uid)
        except ValueError:
            raise DicError(f"--owner takes UID or UID:GID (numbers), got {args.owner!r}") from None
        if os.geteuid() != 0 and owner != (os.getuid(), os.getgid()):
            raise DicError(
                f"--owner {args.owner}: handing files to another user needs root (with rootless "
                "podman, `podman unshare chown` the files instead)"
            )
    arms = tuple(args.arm or (default_arm(),))
    made = make_profile(args.out, tuple(args.host or DEFAULT_HOSTS), force=args.force, arms=arms)
    if owner is not None:
        from dicontrol.security.profile import give_to

        count = give_to(args.out, *owner)
        print(f"{count} files of the roles handed to {owner[0]}:{owner[1]} (ca.key kept)")
    print(
        f"secure profile in {args.out} for arm{'s' if len(arms) > 1 else ''} {', '.join(arms)}: a CA, and for each "
        f"of {len(made)} roles a certificate, a password and a Zenoh configuration; the router's (router.json5) "
        "has the access rules, and one arm's roles reach no other arm's keys.\n"
        f"Start each part with --zenoh-config {args.out}/<arm>/<role>.json5 and tls/ endpoints, or `dic up "
        f"--secure --certs {args.out} --arm ARM`. Keep ca.key and users.txt with the router."
    )
    return 0


def cmd_set(args: argparse.Namespace) -> int:
    from dicontrol.launch.client import SystemClient
    from dicontrol.launch.set_request import SetRequest, apply_set

    def given(name: str) -> tuple[float, ...] | None:
        value = getattr(args, name)
        return None if value is None else tuple(value)

    req = SetRequest(
        stiffness=given("stiffness"),
        damping=given("damping"),
        q0=given("q0"),
        decoupler=None if args.decoupler is None else args.decoupler == "on",
        poses=tuple(tuple(p) for p in args.pose or ()),
        every_s=args.every,
    )

    def show(reply: dict[str, Any], pose: list[float] | None) -> None:
        print(
            json.dumps(reply if pose is None else {"pose": pose, **reply})
            if args.json
            else set_reply_text(reply, pose),
            flush=True,
        )

    with SystemClient(bus_options(args), args.arm, watch_state=len(req.poses) > 1) as client:
        apply_set(client, req, show)
    return 0


def set_reply_text(reply: dict[str, Any], pose: list[float] | None = None) -> str:
    """`dic set`'s answer for people: when the change takes effect, how fast it is reached, the posture solved."""
    lines = [
        ("pose " + ", ".join(f"{v:g}" for v in pose) + ": " if pose is not None else "")
        + f"accepted, in effect from step {reply['effective_k']}"
    ]
    tau = reply.get("time_constant_s")
    if tau:
        lines.append(f"  reached through the agents' filter: 63 % after {1e3 * tau:.0f} ms")
    if "q0" in reply:
        lines.append("  equilibrium posture solved: " + ", ".join(f"{v:.4f}" for v in reply["q0"]) + " rad")
    return "\n".join(lines)


def cmd_status(args: argparse.Namespace) -> int:
    import json
    import sys

    from dicontrol.launch.client import SystemClient
    from dicontrol.launch.status_watch import snapshot, status_frames

    if args.count is not None and args.count < 1:
        raise DicError(f"--count must be at least 1, got {args.count}")
    with SystemClient(bus_options(args), args.arm) as client:
        if args.json:
            print(json.dumps(snapshot(client).to_dict(), indent=2, sort_keys=True))
            return 0
        for snap, text in status_frames(client, args.interval, args.count):
            if sys.stdout.isatty():
                print("\033[H\033[J", end="")
            print(text, flush=True)
            if not snap.alive and not snap.parts:
                print("nothing on the bus: is `dic up` (or `dic router` and the parts) running?", file=sys.stderr)
    return 0


# Options an experiment sets itself, so a user's value would be ignored: refused instead.


def add_robots_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic robots`."""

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


def add_up_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic up`."""
    p = sub.add_parser("up", help="start router, orchestrator, plant and one agent per joint")
    add_system(p)
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--listen", action="append", metavar="ENDPOINT", help=f"router endpoint (default {DEFAULT_ENDPOINT})"
    )
    where.add_argument(
        "--connect",
        metavar="ENDPOINT",
        help="join the router already running there (another arm's, or `dic router`'s) instead of starting one: "
        "several arms on one router, each with its own --arm",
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


def add_record_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic record`."""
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


def add_ros2_bridge_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic ros2-bridge`."""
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


def add_plot_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic plot`."""
    p = sub.add_parser("plot", help="the standard figures of an MCAP recording")
    p.add_argument("recording", type=Path, metavar="FILE.mcap")
    p.add_argument("--out", type=Path, metavar="DIR", help="where the PNGs go (default: beside the recording)")
    p.set_defaults(func=cmd_plot)


def add_certs_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic certs`."""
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
    p.add_argument(
        "--arm",
        action="append",
        metavar="ARM",
        help="an arm id the profile is for (repeatable: one router for several arms; default "
        "$DIC_ARM, else arm): each role once per arm, in DIR/ARM/, whose rules name dic/ARM/ only",
    )
    p.add_argument("--force", action="store_true", help="replace a profile already in DIR")
    p.add_argument(
        "--owner",
        metavar="UID[:GID]",
        help="hand the roles' files to this user (the image's parts run as 10001: "
        "`--owner 10001` for `dic manifests --secure`); ca.key stays yours",
    )
    p.set_defaults(func=cmd_certs)


def add_router_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic router`."""
    p = sub.add_parser("router", help="run a Zenoh router")
    p.add_argument("--listen", action="append", metavar="ENDPOINT")
    add_zenoh_config(p)
    p.set_defaults(func=cmd_router)


def add_plant_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic plant`."""
    p = sub.add_parser("plant", help="run the simulated arm")
    add_bus(p, listen=True)
    p.add_argument("--record", type=Path, help="write k, q, dq, tau per step to this .npy file")
    add_scheduling(p)
    p.set_defaults(func=cmd_plant)


def add_agent_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic agent`."""
    p = sub.add_parser("agent", help="run the agent of one joint")
    add_bus(p, listen=True)
    p.add_argument("--joint", type=int, required=True, help="joint index, from 0")
    add_scheduling(p)
    p.set_defaults(func=cmd_agent)


def add_orchestrator_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic orchestrator`."""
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


def add_set_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic set`."""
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


def add_status_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic status`."""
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
