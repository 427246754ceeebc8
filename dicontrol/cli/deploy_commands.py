"""`dic manifests`: the compose file and Kubernetes manifests of one arm, from its options file."""

from __future__ import annotations

import argparse
import functools
from importlib.metadata import version
from pathlib import Path
from typing import Any

from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import (
    ROUTER_PORT,
)
from dicontrol.options.command_parser import CommandParser
from dicontrol.options.options_file import with_options_file

DEFAULT_IMAGE = f"localhost/dic:{version('dicontrol')}"  # what deploy/build-image tags


def cmd_manifests(args: argparse.Namespace, parser: CommandParser) -> int:
    """`dic manifests`; ``parser`` is `dic`'s, which reads the options file as the orchestrator will."""
    from dicontrol.launch.manifest_writer import ManifestRequest, write_manifests
    from dicontrol.model.arm_file import is_arm_file
    from dicontrol.options.system_options import config_from_args

    parsed = with_options_file(parser, ["orchestrator", "--config", str(args.config)])
    if not parsed.robot:
        raise DicError(f"{args.config} must name the robot (robot: planar3r, ...)")
    robot = parsed.robot
    if is_arm_file(robot):  # the orchestrator reads it from the options file's folder: so does the count here
        parsed.robot = str(args.config.parent / robot)
    joints = len(config_from_args(parsed).q0)
    done = write_manifests(
        ManifestRequest(
            args.config, robot, joints, args.out, args.image, args.port, args.address, args.secure, parsed.arm
        )
    )
    for path in done.files:
        print(f"wrote {path}")
    print(done.how_to_start)
    return 0


def add_manifests_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic manifests`."""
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
