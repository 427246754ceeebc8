"""A command's options read from a YAML or JSON file, for containers and Kubernetes (a mounted file, a
ConfigMap): each key is one of the command's long options without its dashes, turned back into the
command-line arguments it stands for, so the file is checked by the same parser as the flags."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from dic_common.errors import DicError


def file_arguments(path: Path, parser: argparse.ArgumentParser, not_allowed: tuple[str, ...] = ()) -> list[str]:
    """The arguments that the options file at ``path`` stands for, checked against ``parser``'s options.

    A key is a long option with ``-`` or ``_`` between words (``robot``, ``q0``, ``decoupler-rate``); a list
    value is comma-joined (``stiffness: [400, 250, 15]`` is ``--stiffness 400,250,15``) except for a repeatable
    option, where each item is given once (``impair: [...]``); ``true`` turns a switch on, ``false`` or ``null``
    leaves it out. Raises DicError naming the file and the key for an unknown key, a key in ``not_allowed``,
    or a value of the wrong kind.
    """
    import yaml

    try:
        text = path.read_text()
    except OSError as exc:
        raise DicError(f"cannot read the options file {path}: {exc.strerror or exc}") from None
    try:
        data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    except (json.JSONDecodeError, yaml.YAMLError) as exc:
        raise DicError(f"{path} is not valid {'JSON' if path.suffix == '.json' else 'YAML'}: {exc}") from None
    if data is None:
        return []
    if not isinstance(data, dict):
        raise DicError(f"{path} must hold a map of option: value, got {type(data).__name__}")
    actions = {opt[2:]: a for a in parser._actions for opt in a.option_strings if opt.startswith("--")}
    out: list[str] = []
    for key, value in data.items():
        name = str(key).replace("_", "-")
        action = actions.get(name)
        if action is None or name in not_allowed or name == "help":
            valid = sorted(k for k in actions if k not in not_allowed and k != "help")
            raise DicError(f"{path}: unknown option {key!r}; valid: {', '.join(valid)}")
        flag = f"--{name}"
        if value is None or value is False:
            continue
        if action.nargs == 0:  # a switch
            if value is not True:
                raise DicError(f"{path}: {key} is a switch: give true or false, got {value!r}")
            out.append(flag)
        elif isinstance(action, argparse._AppendAction):
            for item in value if isinstance(value, list) else [value]:
                out += [flag, _scalar(path, key, item)]
        else:
            out += [flag, ",".join(_scalar(path, key, v) for v in value) if isinstance(value, list)
                    else _scalar(path, key, value)]
    return out


def _scalar(path: Path, key: Any, value: Any) -> str:
    if isinstance(value, bool) or not isinstance(value, str | int | float):
        raise DicError(f"{path}: {key} takes a number or text (or a list of them), got {value!r}")
    return str(value)
