"""docs/cli.md: every command's help, as the parser gives it (a test fails when the committed page is stale).

python -m dicontrol.cli.cli_doc > docs/cli.md
"""

from __future__ import annotations

import functools
import os
from unittest import mock

WIDTH = 100  # columns of the help text, whatever the terminal


def render_cli_doc() -> str:
    """The Markdown page: the top-level help, then each command's, in the parser's order."""
    with mock.patch.dict(os.environ, {k: v for k, v in os.environ.items() if not k.startswith("DIC_")}, clear=True):
        from dicontrol.cli.main import build_parser_and_commands

        parser, commands = build_parser_and_commands()  # defaults from the environment ($DIC_ARM, ...): plain here
    from dicontrol.bus.zenoh_bus import DEFAULT_ENDPOINT
    from dicontrol.common.exit_codes import MEANINGS
    from dicontrol.model.chain_model import CHAIN_DAMPING_RATIO
    from dicontrol.protocol.keys import DEFAULT_ARM, Keys

    out = [
        "# The `dic` command line",
        "",
        "Generated from the parser by `python -m dicontrol.cli.cli_doc > docs/cli.md`; "
        "`tests/cli/test_cli_doc.py` fails when this page is stale.",
        "",
        "Lists are in task-coordinate order (`dic robots` prints each arm's: planar3r x, z, φ; panda x, y, z, "
        "rx, ry, rz, q2; …), in SI units (N/m, N m/rad, N s/m, rad, kg). Damping defaults to critical for the "
        "arm's own task-space inertia at q0 (plus `--inertia`); the synthetic chains' to a ratio of "
        f"{CHAIN_DAMPING_RATIO:g} of it (their light distal links cannot carry more at 1 kHz). `dic up` listens on "
        f"`{DEFAULT_ENDPOINT}` by default, so outside tools can connect as Zenoh clients and read "
        f"`{Keys(DEFAULT_ARM).plant_state}`, `{Keys(DEFAULT_ARM).plant_ee}` or put `{Keys(DEFAULT_ARM).plant_wrench}` "
        "([wire.md](wire.md)).",
        "",
        "Every command exits with one code per outcome; a result that judges itself says `passed` (true or "
        "false) in its results files:",
        "",
        "| exit code | meaning |",
        "| --- | --- |",
        *(f"| {code} | {text} |" for code, text in MEANINGS.items()),
        "",
    ]
    for name, p in [("", parser), *commands.items()]:
        p.formatter_class = functools.partial(p.formatter_class, width=WIDTH)  # type: ignore[call-arg]
        out += [f"## `dic {name}`" if name else "## `dic`", "", "```", p.format_help().rstrip(), "```", ""]
    return "\n".join(out)


if __name__ == "__main__":
    print(render_cli_doc(), end="")
