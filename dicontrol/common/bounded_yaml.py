"""The one YAML reader of dic: safe tags only, no aliases, and a size cap.

Every YAML the project reads goes through ``load_yaml``: arm settings (and their served copies), options
files, impairment files, study files. YAML's aliases let a few hundred bytes stand for millions of nodes (an
"alias bomb"); none of these files needs them, so an alias is refused where it appears, as is a text over
MAX_YAML_BYTES.
"""

from __future__ import annotations

from typing import Any

import yaml

MAX_YAML_BYTES = 1_000_000  # the largest YAML text read [bytes]: far above any settings, options or study file


class YamlRefused(yaml.YAMLError):
    """A YAML text refused before it was built: an alias, or too large (a YAMLError, as a syntax error is)."""


class _NoAliases(yaml.SafeLoader):
    """yaml.SafeLoader refusing every alias (``*name``) when it meets one."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            raise YamlRefused(f"an alias (*name) at line {mark.line + 1}, column {mark.column + 1}: dic reads none")
        return super().compose_node(parent, index)


def load_yaml(text: str, max_bytes: int = MAX_YAML_BYTES) -> Any:
    """The data of the YAML ``text`` (safe tags only); YamlRefused for an alias, a text over ``max_bytes`` or one
    nested too deeply to read, yaml.YAMLError for bad syntax."""
    size = len(text.encode())
    if size > max_bytes:
        raise YamlRefused(f"{size:,} bytes, more than the {max_bytes:,} a YAML file may hold here")
    try:
        return yaml.load(text, Loader=_NoAliases)  # noqa: S506 - _NoAliases is a SafeLoader
    except RecursionError:  # a few kilobytes of nested brackets: refused like any other bad text
        raise YamlRefused("nested too deeply to read") from None
