"""A part's log lines on the bus (``dic/<arm>/log/<part>``), so that a recording holds every part's.

Only the ``dic`` loggers, INFO and above, at most ``MAX_PER_S`` lines a second (a flood of rejected
messages must not flood the bus too): the rest are counted, and the count is sent with the next line.
Payload (msgpack map): ``{level: "INFO"|"WARNING"|..., name: logger, message: str, dropped: int}``.
"""

from __future__ import annotations

import logging
import time
from typing import Any

from dicontrol.bus.interface import Bus
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.wire import encode_map

MAX_PER_S = 20
MAX_MESSAGE = 2000  # characters kept of one line
LEVELS = ("DEBUG", "INFO", "WARNING", "ERROR", "CRITICAL")


class BusLogHandler(logging.Handler):
    def __init__(self, bus: Bus, keys: Keys, part: str) -> None:
        super().__init__(level=logging.INFO)
        self.pub = bus.publisher(keys.log(part))
        self.window_start = time.monotonic()
        self.sent_in_window = 0
        self.dropped = 0

    def emit(self, record: logging.LogRecord) -> None:
        if not record.name.startswith("dic"):
            return
        now = time.monotonic()
        if now - self.window_start >= 1.0:
            self.window_start, self.sent_in_window = now, 0
        if self.sent_in_window >= MAX_PER_S:
            self.dropped += 1
            return
        self.sent_in_window += 1
        try:
            line: dict[str, Any] = {
                "level": record.levelname,
                "name": record.name,
                "message": record.getMessage()[:MAX_MESSAGE],
                "dropped": self.dropped,
            }
            self.pub.put(encode_map(line))
            self.dropped = 0
        except Exception:  # a log line must never take a part down
            self.handleError(record)


def log_to_bus(bus: Bus, keys: Keys, part: str) -> BusLogHandler:
    """Send this process's ``dic`` log lines to the bus from now on; returns the handler (remove it to stop)."""
    handler = BusLogHandler(bus, keys, part)
    logging.getLogger().addHandler(handler)
    return handler


def stop_logging_to_bus(handler: BusLogHandler) -> None:
    logging.getLogger().removeHandler(handler)
    handler.pub.undeclare()
