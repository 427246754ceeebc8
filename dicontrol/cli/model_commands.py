"""`dic import-model`: a URDF or MJCF arm into dic's model and settings files."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from dicontrol.config.command_defaults import (
    LAG_S,
)
from dicontrol.options.command_parser import CommandParser
from dicontrol.options.system_options import floats


def names(text: str) -> tuple[str, ...]:
    values = tuple(v.strip() for v in text.split(",") if v.strip())
    if not values:
        raise argparse.ArgumentTypeError(f"expected comma-separated names, got {text!r}")
    return values


IMPORT_HELP = (
    "import an arm from a URDF or MJCF file: write its model (N.xml) and settings (N.yaml), then run "
    "any command with --robot N.yaml"
)


def add_import_model(p: argparse.ArgumentParser) -> None:
    """The options of `dic import-model`."""
    p.add_argument("source", type=Path, metavar="SOURCE", help="the arm's .urdf or MJCF .xml file")
    p.add_argument(
        "--ee",
        required=True,
        metavar="LINK_OR_SITE",
        help="the end effector: a site of the source, or a link (body) whose origin becomes the ee site",
    )
    p.add_argument("--name", required=True, help="the arm's name: the files are DIR/NAME.xml and DIR/NAME.yaml")
    p.add_argument("--out", type=Path, default=Path("."), metavar="DIR", help="folder to write into (default .)")
    p.add_argument(
        "--lock",
        type=names,
        default=(),
        metavar="J1,J2",
        help="joints held at 0 (a gripper's fingers, a wrist to leave out); every other joint must be a hinge",
    )
    p.add_argument(
        "--keep",
        type=names,
        metavar="J1,J2",
        help="the joints to control, every other one held at 0 (instead of --lock)",
    )
    p.add_argument(
        "--task",
        type=names,
        metavar="C1,C2",
        help="task coordinates, one per kept joint (x y z rx ry rz phi q<i>; default: the pose for 6 "
        "joints, the pose and q2 for 7)",
    )
    p.add_argument(
        "--q0",
        type=floats,
        metavar="RAD,...",
        help="start posture [rad] (default: the best-conditioned of seeded postures within the limits)",
    )
    p.add_argument(
        "--stiffness",
        type=floats,
        metavar="K,...",
        help="default task stiffness [N/m, N m/rad] (default 800 N/m, 40 N m/rad, 20 on a joint angle)",
    )
    p.add_argument(
        "--armature",
        type=float,
        metavar="KG_M2",
        help="rotor inertia where the source has none (default: the catalogue panda's per N m of torque limit)",
    )
    p.add_argument(
        "--damping",
        type=float,
        metavar="NMS_PER_RAD",
        help="joint viscous damping where the source has none (default: as --armature)",
    )
    p.add_argument(
        "--friction",
        type=float,
        metavar="N_M",
        help="joint Coulomb friction where the source has none (default: as --armature)",
    )
    p.add_argument(
        "--lag",
        type=float,
        default=LAG_S,
        metavar="S",
        help=f"the torque actuators' first-order time constant (default {LAG_S:g} s)",
    )
    p.add_argument("--effort", type=float, metavar="N_M", help="torque limit for joints the source gives none")
    p.set_defaults(func=cmd_import_model)


def cmd_import_model(args: argparse.Namespace) -> int:
    from dicontrol.importer.import_model import ImportOptions, import_model, summary

    opts = ImportOptions(
        source=args.source,
        ee=args.ee,
        name=args.name,
        out=args.out,
        lock=args.lock,
        keep=args.keep,
        task=args.task,
        q0=args.q0,
        stiffness=args.stiffness,
        armature=args.armature,
        damping=args.damping,
        friction=args.friction,
        lag_s=args.lag,
        effort=args.effort,
    )
    print("\n".join(summary(import_model(opts))))
    return 0


def add_import_model_parser(sub: Any, parser: CommandParser) -> None:
    """Declare `dic import-model`."""
    add_import_model(sub.add_parser("import-model", help=IMPORT_HELP))
