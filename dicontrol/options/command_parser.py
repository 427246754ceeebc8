"""An ArgumentParser that keeps what each of its long options is, so that options files are checked against the
same declarations as the flags, with argparse's public interface only."""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

_NUMBER = r"(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
# A value that argparse would take for an option because it begins with a minus: a negative number, alone or
# first in a comma-separated list (``-0.1,-0.2,0.1``). argparse itself lets a lone negative number through only.
NEGATIVE_VALUE = re.compile(rf"^-{_NUMBER}(?:,\s*-?{_NUMBER})*$")


@dataclass(frozen=True)
class Option:
    """One long option as declared: its flag, argparse's ``action`` keyword (store, store_true, append, ...),
    its ``type`` and ``choices`` (None where not given)."""

    flag: str
    action: str
    type: Any
    choices: Any

    @property
    def switch(self) -> bool:
        return self.action in ("store_true", "store_false")

    @property
    def repeatable(self) -> bool:
        return self.action == "append"


class CommandParser(argparse.ArgumentParser):
    """ArgumentParser recording its long options (``options``: name without dashes -> Option) and, for the
    top-level parser, its commands' parsers (``commands``: full name -> parser, set by the one building it)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.options: dict[str, Option] = {}  # before argparse's own __init__ adds --help through add_argument
        self.commands: dict[str, CommandParser] = {}
        super().__init__(*args, **kwargs)

    def add_argument(self, *args: Any, **kwargs: Any) -> argparse.Action:
        action = super().add_argument(*args, **kwargs)
        kind = kwargs.get("action", "store")
        for flag in args:
            if isinstance(flag, str) and flag.startswith("--"):
                self.options[flag[2:]] = Option(
                    flag, kind if isinstance(kind, str) else "store", kwargs.get("type"), kwargs.get("choices")
                )
        return action

    def parse_known_args(  # type: ignore[override]
        self,
        args: Sequence[str] | None = None,
        namespace: argparse.Namespace | None = None,
    ) -> tuple[argparse.Namespace, list[str]]:
        """argparse's, after joining each option that takes a value to a next word that begins with a minus and is a
        number or a list of numbers (``--q0 -0.1,-0.2`` reads as ``--q0=-0.1,-0.2``, as users type it)."""
        words = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(self._join_negative_values(words), namespace)

    def _takes_value(self, name: str) -> bool:
        """Whether long option ``name`` takes a value, in this parser or any of its commands' (at any depth)."""
        own = self.options.get(name)
        return (own is not None and not own.switch) or any(c._takes_value(name) for c in self.commands.values())

    def _join_negative_values(self, words: list[str]) -> list[str]:
        joined: list[str] = []
        i = 0
        while i < len(words):
            word = words[i]
            if word == "--":
                joined.extend(words[i:])
                break
            if (
                word.startswith("--")
                and "=" not in word
                and i + 1 < len(words)
                and NEGATIVE_VALUE.match(words[i + 1])
                and self._takes_value(word[2:])
            ):
                joined.append(f"{word}={words[i + 1]}")
                i += 2
                continue
            joined.append(word)
            i += 1
        return joined
