"""The `dic` command line: each command is declared by its module (part_commands.py, model_commands.py,
deploy_commands.py, experiment_commands.py, study_commands.py), in the order `dic --help` lists them; here the
parser is put together, and a command line parsed and dispatched with one exit code per outcome (the options
themselves live in dicontrol.options)."""

from __future__ import annotations

import sys
from collections.abc import Sequence

from dicontrol.cli import (
    deploy_commands,
    experiment_commands,
    model_commands,
    part_commands,
    study_commands,
)
from dicontrol.common.errors import DicError
from dicontrol.options.command_parser import CommandParser
from dicontrol.options.options_file import with_options_file
from dicontrol.runtime.lifecycle import setup_logging


def build_parser_and_commands() -> tuple[CommandParser, dict[str, CommandParser]]:
    """The `dic` command line, and every command's own parser by its full name."""
    parser = CommandParser(prog="dic", description="Decentralized impedance control over Zenoh.")
    parser.add_argument("--log-level", default="INFO", choices=["DEBUG", "INFO", "WARNING", "ERROR"])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=CommandParser)

    esub = None
    for declare in (
        part_commands.add_robots_parser,
        model_commands.add_import_model_parser,
        part_commands.add_up_parser,
        part_commands.add_record_parser,
        part_commands.add_ros2_bridge_parser,
        part_commands.add_plot_parser,
        part_commands.add_certs_parser,
        part_commands.add_router_parser,
        part_commands.add_plant_parser,
        part_commands.add_agent_parser,
        part_commands.add_orchestrator_parser,
        deploy_commands.add_manifests_parser,
        part_commands.add_set_parser,
        part_commands.add_status_parser,
        experiment_commands.add_experiment_parser,
        study_commands.add_study_parser,
        experiment_commands.add_optimize_posture_parser,
        experiment_commands.add_report_parser,
        experiment_commands.add_fuzz_parser,
        experiment_commands.add_soak_parser,
        experiment_commands.add_bench_parser,
    ):
        esub = declare(sub, parser) or esub  # the experiments' own sub-commands, from `dic experiment`'s
    assert esub is not None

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
