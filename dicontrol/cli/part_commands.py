"""`dic robots`, the parts alone (`router`, `plant`, `agent`, `orchestrator`), `up`, `set` and `status`."""

from __future__ import annotations

import argparse
import json
import logging
import os
from typing import Any

from dicontrol.bus.zenoh_bus import DEFAULT_ENDPOINT
from dicontrol.common.errors import DicError
from dicontrol.config.system_config import SystemConfig
from dicontrol.model.robots import ROBOTS
from dicontrol.options.system_options import bus_options, config_from_args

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
            endpoint=(args.listen or [DEFAULT_ENDPOINT])[0],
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
    made = make_profile(args.out, tuple(args.host or DEFAULT_HOSTS), force=args.force)
    if owner is not None:
        from dicontrol.security.profile import give_to

        count = give_to(args.out, *owner)
        print(f"{count} files of the roles handed to {owner[0]}:{owner[1]} (ca.key kept)")
    print(
        f"secure profile in {args.out}: a CA, and for each of {len(made)} roles ({', '.join(made)}) a "
        f"certificate, a password and a Zenoh configuration; the router's (router.json5) has the access rules.\n"
        f"Start each part with --zenoh-config {args.out}/<role>.json5 and tls/ endpoints, or `dic up --secure "
        f"--certs {args.out}`. Keep ca.key and users.txt with the router."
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
    from dicontrol.cli.status import run_status
    from dicontrol.launch.client import SystemClient

    if args.count is not None and args.count < 1:
        raise DicError(f"--count must be at least 1, got {args.count}")
    with SystemClient(bus_options(args), args.arm) as client:
        return run_status(client, args.json, args.interval, args.count)


# Options an experiment sets itself, so a user's value would be ignored: refused instead.
