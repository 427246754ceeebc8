"""`dic manifests`: the compose file and Kubernetes manifests of one arm, from its options file."""

from __future__ import annotations

import argparse
from importlib.metadata import version

from dicontrol.common.errors import DicError
from dicontrol.options.command_parser import CommandParser

DEFAULT_IMAGE = f"localhost/dic:{version('dicontrol')}"  # what deploy/build-image tags


def cmd_manifests(args: argparse.Namespace, parser: CommandParser) -> int:
    """`dic manifests`; ``parser`` is `dic`'s, which reads the options file as the orchestrator will."""
    from dicontrol.launch.manifest_writer import ManifestRequest, write_manifests
    from dicontrol.model.arm_file import is_arm_file
    from dicontrol.options.options_file import with_options_file
    from dicontrol.options.system_options import config_from_args

    parsed = with_options_file(parser, ["orchestrator", "--config", str(args.config)])
    if not parsed.robot:
        raise DicError(f"{args.config} must name the robot (robot: planar3r, ...)")
    robot = parsed.robot
    if is_arm_file(robot):  # the orchestrator reads it from the options file's folder: so does the count here
        parsed.robot = str(args.config.parent / robot)
    joints = len(config_from_args(parsed).q0)
    done = write_manifests(
        ManifestRequest(args.config, robot, joints, args.out, args.image, args.port, args.address, args.secure)
    )
    for path in done.files:
        print(f"wrote {path}")
    print(done.how_to_start)
    return 0
