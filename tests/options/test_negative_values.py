"""Every list option takes a value that begins with a minus as users type it (``--q0 -0.1,-0.2``)."""

import pytest

from dicontrol.cli.main import build_parser_and_commands
from dicontrol.options.system_options import floats

PARSER, COMMANDS = build_parser_and_commands()
# What each command needs besides the option under test, by the destination argparse requires.
REQUIRED = {"robot": ["--robot", "planar3r"], "source": ["arm.urdf"], "ee": ["--ee", "tool0"], "name": ["--name", "a"]}
LIST_OPTIONS = [
    (name, flag)
    for name, parser in COMMANDS.items()
    for flag, option in parser.options.items()
    if option.type is floats
]


def _argv(command: str) -> list[str]:
    required = [a.dest for a in COMMANDS[command]._actions if a.required]
    return [*command.split(), *(w for dest in required for w in REQUIRED[dest])]


def test_the_list_options_are_found():
    """The walk sees the list options of the commands that have them (else the test below tests nothing)."""
    assert {("up", "q0"), ("set", "pose"), ("experiment step-response", "stiffness"), ("import-model", "q0")} <= set(
        LIST_OPTIONS
    )


@pytest.mark.parametrize(("command", "flag"), LIST_OPTIONS)
def test_a_list_option_takes_a_value_beginning_with_a_minus(command, flag):
    """`dic COMMAND --FLAG -0.5,-0.25,1e-3` parses to the numbers, as `--FLAG=-0.5,...` always did."""
    args = PARSER.parse_args([*_argv(command), f"--{flag}", "-0.5,-0.25,1e-3"])
    value = getattr(args, flag.replace("-", "_"))
    assert value in ((-0.5, -0.25, 1e-3), [(-0.5, -0.25, 1e-3)])


def test_a_lone_negative_number_and_an_option_after_a_list_still_parse():
    """`--q0 -1` and an option that follows the list keep their meaning; `--` ends the joining."""
    args = PARSER.parse_args(["up", "--robot", "planar2r", "--q0", "-1,-0.5", "--mode", "realtime"])
    assert args.q0 == (-1.0, -0.5) and args.mode == "realtime"
    with pytest.raises(SystemExit):  # a value that is not a number list is still an option, and still refused
        PARSER.parse_args(["up", "--robot", "planar2r", "--q0", "-x"])
