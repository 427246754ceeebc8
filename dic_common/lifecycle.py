"""Process edges: clean shutdown on signals, fetching the resolved configuration."""

from __future__ import annotations

import logging
import signal
import time
from types import FrameType

import zenoh

from dic_common.bus import query_one
from dic_common.config import SystemConfig
from dic_common.errors import BusTimeout, ConfigError, WireError
from dic_common.keys import Keys
from dic_common.wire import decode_map

log = logging.getLogger("dic")


class Shutdown(Exception):
    """Raised in the main thread by SIGINT/SIGTERM so every loop unwinds and closes."""


def install_signal_handlers() -> None:
    def handler(signum: int, frame: FrameType | None) -> None:
        raise Shutdown(signal.Signals(signum).name)

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


def fetch_config(session: zenoh.Session, keys: Keys, timeout_s: float, part: str) -> SystemConfig:
    """Ask the orchestrator for the resolved configuration, retrying until ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    next_note = time.monotonic() + 2.0
    while True:
        payload = query_one(session, keys.config, timeout_s=0.5)
        if payload is not None:
            try:
                return SystemConfig.from_dict(decode_map(payload, "config"))
            except (ConfigError, WireError) as exc:
                raise ConfigError(f"{part}: the orchestrator's configuration is invalid: {exc}") from exc
        now = time.monotonic()
        if now > deadline:
            raise BusTimeout(
                f"{part}: no configuration on {keys.config} for {timeout_s:.0f} s: is `dic orchestrator` "
                f"running with --arm {keys.arm} and connected to the same router?"
            )
        if now > next_note:
            log.info("%s: waiting for the orchestrator on %s", part, keys.config)
            next_note = now + 5.0
        time.sleep(0.1)
