"""A command's options read from a YAML or JSON file, for containers and Kubernetes (a mounted file, a
ConfigMap): each key is one of the command's long options without its dashes, turned back into the
command-line arguments it stands for, so the file is checked by the same parser as the flags."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from dicontrol.common.bounded_yaml import load_yaml
from dicontrol.common.errors import DicError, quoted
from dicontrol.options.command_parser import CommandParser, Option

OWN = ("config", "config-json")  # the options that name a configuration cannot come from one


def with_options_file(parser: CommandParser, argv: list[str]) -> argparse.Namespace:
    """``argv`` parsed with its --config file's arguments placed before the command line's own (which win)."""
    args = parser.parse_args(argv)
    if getattr(args, "config", None) is None:
        return args
    if args.config_json:
        raise DicError("give --config FILE or --config-json, not both")
    at = argv.index(args.command) + 1
    own = file_arguments(args.config, parser.commands[args.command], OWN)
    return parser.parse_args([*argv[:at], *own, *argv[at:]])


def file_arguments(path: Path, parser: CommandParser, not_allowed: tuple[str, ...] = ()) -> list[str]:
    """The arguments that the options file at ``path`` stands for, checked against ``parser``'s options.

    A key is a long option with ``-`` or ``_`` between words (``robot``, ``q0``, ``decoupler-rate``); a list
    value is comma-joined (``stiffness: [400, 250, 15]`` is ``--stiffness=400,250,15``) except for a repeatable
    option, where each item is given once (``impair: [...]``); ``true`` turns a switch on, ``false`` or ``null``
    leaves it out. A relative file path (``impair-file``, ``zenoh-config``) is taken from the options file's
    folder. Raises DicError naming the file and the key for an unknown key, a key in ``not_allowed``, or a
    value the option would refuse (its type and choices are checked here).
    """
    import yaml

    try:
        text = path.read_text()
    except OSError as exc:
        raise DicError(f"cannot read the options file {path}: {exc.strerror or exc}") from None
    try:
        data = json.loads(text) if path.suffix == ".json" else load_yaml(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise DicError(f"{path} is not valid {'JSON' if path.suffix == '.json' else 'YAML'}: {exc}") from None
    if data is None:
        return []
    if not isinstance(data, dict):
        raise DicError(f"{path} must hold a map of option: value, got {type(data).__name__}")
    return mapping_arguments(data, str(path), parser, not_allowed, base=path.parent)


def mapping_arguments(
    data: dict[Any, Any], where: str, parser: CommandParser, not_allowed: tuple[str, ...] = (), base: Path | None = None
) -> list[str]:
    """The arguments a map of option: value stands for, as in an options file (``file_arguments``); errors name
    ``where`` and the key; a relative file path is taken from ``base`` (default: as given)."""
    options = parser.options
    out: list[str] = []
    for key, value in data.items():
        name = str(key).replace("_", "-")
        option = options.get(name)
        if option is None or name in not_allowed or name == "help":
            valid = sorted(k for k in options if k not in not_allowed and k != "help")
            raise DicError(f"{where}: unknown option {quoted(key)}; valid: {', '.join(valid)}")
        flag = option.flag
        if option.switch:
            if not isinstance(value, bool) and value is not None:
                raise DicError(f"{where}: {key} is a switch: give true or false, got {quoted(value)}")
            if value:
                out.append(flag)
            continue
        if value is None:
            continue
        if isinstance(value, bool):  # YAML reads yes/no/on/off as booleans: never what a value option meant
            raise DicError(f"{where}: {key} takes a value, got {quoted(value)} (quote it if it is text)")
        items = (
            (value if isinstance(value, list) else [value])
            if option.repeatable
            else [",".join(_scalar(where, key, v) for v in value) if isinstance(value, list) else value]
        )
        for item in items:
            text_value = _scalar(where, key, item)
            _check(where, key, option, text_value)
            if option.type is Path and not Path(text_value).is_absolute():
                text_value = str((base or Path()) / text_value)
            out.append(f"{flag}={text_value}")  # one token: a value may start with '-' (q0: [-0.5, ...])
    return out


def _scalar(where: str, key: Any, value: Any) -> str:
    if isinstance(value, bool) or not isinstance(value, str | int | float):
        raise DicError(f"{where}: {key} takes a number or text (or a list of them), got {quoted(value)}")
    return str(value)


def _check(where: str, key: Any, option: Option, text: str) -> None:
    """The option's own conversion and choices, with the error naming the file and the key."""
    try:
        converted = option.type(text) if callable(option.type) else text
    except (argparse.ArgumentTypeError, ValueError, TypeError, DicError) as exc:
        raise DicError(f"{where}: {key}: {exc}") from None
    if option.choices is not None and converted not in option.choices:
        raise DicError(f"{where}: {key} must be one of {', '.join(map(str, option.choices))}, got {quoted(text)}")
