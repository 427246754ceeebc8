"""`dic experiment ...`: each experiment's own options, declared once for the command line and for studies
(the command sets what each runs: dicontrol.cli.main)."""

from __future__ import annotations

import argparse
from typing import Any

from coupler.path import SHAPES as PATH_SHAPES
from dicontrol.config.command_defaults import (
    CONTACT_APPROACH_S,
    CONTACT_DEPTH_M,
    CONTACT_GAP_M,
    DECOUPLER_RATES_HZ,
    HOLD_PUSHES,
    HOLD_S,
    MARGIN_RUN_S,
    MAX_DELAY_S,
    REALTIME_S,
)
from dicontrol.config.system_config import default_of
from dicontrol.options.command_parser import CommandParser
from dicontrol.options.system_options import add_arm, add_system, add_zenoh_config, floats


def add_experiment_parsers(sub: Any) -> Any:
    """`dic experiment` and its experiments under ``sub`` (the command line's subparsers); return theirs."""
    p = sub.add_parser("experiment", help="run an experiment on the distributed system")
    esub = p.add_subparsers(dest="experiment", required=True, parser_class=CommandParser)

    def experiment(name: str, help_text: str, axis: bool = False, attach: bool = False) -> argparse.ArgumentParser:
        e = esub.add_parser(name, help=help_text)
        add_system(e, duration=False, robot_required=not attach)  # attached, the running arm says which robot
        add_arm(e)
        if axis:
            e.add_argument("--axis", default="x", help="task coordinate of the force (default x)")
        e.add_argument("--out", default=f"out/{name}", help=f"output directory (default out/{name})")
        e.add_argument(
            "--in-process",
            action="store_true",
            help="run the lockstep parts in this process on the in-memory bus instead of launching "
            "them (the same parts and trajectory; real-time measurements still launch processes)",
        )
        return e

    def attachable(e: argparse.ArgumentParser) -> None:
        e.add_argument(
            "--connect",
            metavar="ENDPOINT",
            help="run on the arm already running there (its own configuration; other hosts, "
            "containers) instead of launching one; system flags other than --robot (optional then) "
            "are refused",
        )
        add_zenoh_config(e)

    e = experiment("static-stiffness", "effective stiffness with and without decoupler (figs. 4-5)", attach=True)
    e.add_argument(
        "--coordinates",
        type=lambda s: tuple(c.strip() for c in s.split(",") if c.strip()),
        help="probe and fit only these task coordinates, comma-separated (default: all loadable)",
    )
    attachable(e)
    attachable(
        experiment("step-response", "step force against the theory of eq. 24 (figs. 6-7)", axis=True, attach=True)
    )
    e = experiment("decoupler-rate", "step response against eq. 24 for several decoupler rates", axis=True)
    e.add_argument(
        "--rates",
        type=floats,
        default=DECOUPLER_RATES_HZ,
        help="decoupler rates, Hz, comma-separated (each must divide --rate; default "
        f"{','.join(f'{r:g}' for r in DECOUPLER_RATES_HZ)})",
    )
    e = experiment("path", "move the equilibrium along a line or circle; tracking and stiffness")
    e.add_argument("--shape", default=PATH_SHAPES[0], choices=PATH_SHAPES)
    e.add_argument(
        "--amplitude", type=float, help=f"line length / circle radius, m (default {default_of('path_amplitude_m'):g})"
    )
    e.add_argument("--period", type=float, help=f"duration of the path, s (default {default_of('path_period_s'):g})")
    e.add_argument(
        "--no-feedforward",
        action="store_true",
        help="rows carry no equilibrium velocity (theta_dot_d = 0): the arm lags the path",
    )
    experiment("large-displacement", "stiffness error against displacement, with/without eq. 41", axis=True)
    e = experiment("delay-margin", "smallest link delay that makes the arm unstable, measured and predicted")
    e.add_argument(
        "--link",
        default="both",
        choices=["angle", "local", "both"],
        help="angle: every peer link; local: each joint's own sense and cmd links; both (default)",
    )
    e.add_argument(
        "--max-delay", type=float, default=MAX_DELAY_S, help=f"largest delay swept, s (default {MAX_DELAY_S:g})"
    )
    e.add_argument(
        "--run-s",
        type=float,
        default=MARGIN_RUN_S,
        help=f"simulated seconds each delay runs, s (default {MARGIN_RUN_S:g}; a slow growth needs them)",
    )

    e = experiment(
        "contact",
        "press into a surface: force against theory with and without the decoupler, the "
        "approach, the wrench estimate, and the contact's delay margin",
    )
    e.add_argument(
        "--depth",
        type=float,
        default=CONTACT_DEPTH_M,
        help=f"equilibrium behind the surface, m (default {CONTACT_DEPTH_M:g})",
    )
    e.add_argument(
        "--gap",
        type=float,
        default=CONTACT_GAP_M,
        help=f"without --environment: the default soft wall's gap in front of the tip at the start, m "
        f"(default {CONTACT_GAP_M:g})",
    )
    e.add_argument(
        "--approach",
        type=float,
        default=CONTACT_APPROACH_S,
        metavar="S",
        help=f"seconds the equilibrium takes along the line into the surface (default "
        f"{CONTACT_APPROACH_S:g}; 0: at once)",
    )
    e.add_argument("--no-margin", action="store_true", help="skip the contact delay margin (its sweep of runs)")
    e.add_argument(
        "--max-delay",
        type=float,
        default=MAX_DELAY_S,
        help=f"largest delay the margin sweeps, s (default {MAX_DELAY_S:g})",
    )

    e = experiment(
        "splits",
        "each joint's loop in its agent or in its drive, side by side: stiffness, step response, "
        "delay margins, real-time late share and CPU per part",
    )
    e.add_argument(
        "--realtime-s",
        type=float,
        default=REALTIME_S,
        help=f"wall seconds of each real-time run (default {REALTIME_S:g})",
    )

    e = experiment(
        "realtime-hold",
        "the arm held in real time under a few pushes: the late share of command periods "
        "and the stiffness along the pushed axis",
        axis=True,
    )
    e.add_argument(
        "--duration", type=float, default=HOLD_S, metavar="S", help=f"wall seconds the arm is held (default {HOLD_S:g})"
    )
    e.add_argument(
        "--pushes",
        type=int,
        default=HOLD_PUSHES,
        help=f"pushes along --axis, each held for half a push cycle (default {HOLD_PUSHES})",
    )

    return esub


def experiment_parser(name: str) -> CommandParser:
    """The parser of `dic experiment NAME` alone (for a study's points: their options without the command)."""
    top = CommandParser(prog="dic")
    esub = add_experiment_parsers(top.add_subparsers(dest="command", required=True, parser_class=CommandParser))
    parser: CommandParser = esub.choices[name]
    return parser
