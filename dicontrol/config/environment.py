"""The environment variables that stand for a part's flags where flags are awkward (containers, Kubernetes)."""

from __future__ import annotations

import os

from dicontrol.protocol.keys import DEFAULT_ARM

ENVIRONMENT = {  # flag: the variable read when the flag is not given
    "connect": "DIC_CONNECT",  # comma-separated endpoints
    "zenoh_config": "DIC_ZENOH_CONFIG",
    "arm": "DIC_ARM",
}


def environment_default(flag: str) -> str | None:
    """The value of ``flag``'s variable (ENVIRONMENT), None when unset or empty."""
    return os.environ.get(ENVIRONMENT[flag]) or None


def default_arm() -> str:
    """Every command's --arm default: $DIC_ARM, else DEFAULT_ARM."""
    return environment_default("arm") or DEFAULT_ARM
