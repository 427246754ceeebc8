"""`dic router`: a Zenoh router in its own process, for every part to connect to."""

from __future__ import annotations

import logging
import threading
from pathlib import Path

from dicontrol.bus.zenoh_bus import BusOptions, open_session
from dicontrol.runtime.lifecycle import Shutdown, install_signal_handlers

log = logging.getLogger("dic.router")


def main(listen: tuple[str, ...], config_file: Path | None = None) -> int:
    install_signal_handlers()
    session = open_session(BusOptions(connect=(), listen=listen, mode="router", config_file=config_file))
    log.info("router listening on %s", ", ".join(listen))
    if config_file is None:
        log.warning(
            "router: INSECURE: no access control, authentication or encryption; any program that "
            "reaches %s can move a joint (fine on a laptop). The secure profile: `dic certs --out DIR`, "
            "then `dic up --secure --certs DIR`, or each part with --zenoh-config DIR/<arm>/<role>.json5",
            ", ".join(listen),
        )
    try:
        stop = threading.Event()
        while not stop.wait(timeout=1.0):
            pass
    except Shutdown:
        pass
    finally:
        session.close()
    return 0
