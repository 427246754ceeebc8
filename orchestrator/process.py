"""`dic orchestrator`: the orchestrator as an OS process on Zenoh."""

from __future__ import annotations

import logging

from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus
from dicontrol.config.system_config import SystemConfig
from dicontrol.protocol.keys import Keys
from dicontrol.runtime.bus_log import log_to_bus, stop_logging_to_bus
from dicontrol.runtime.lifecycle import Shutdown, install_signal_handlers, refuse_a_second, write_stats
from orchestrator.orchestrator_part import Orchestrator

log = logging.getLogger("dic.orchestrator")


def main(opts: BusOptions, cfg: SystemConfig) -> int:
    """Serve ``cfg`` and schedule gains until SIGINT/SIGTERM."""
    install_signal_handlers()
    bus = ZenohBus.open(opts, "orchestrator")
    bus_log = log_to_bus(bus, Keys(cfg.arm), "orchestrator")
    orch: Orchestrator | None = None
    try:
        refuse_a_second(bus, Keys(cfg.arm), "orchestrator")
        orch = Orchestrator(bus, cfg)
        log.info(
            "orchestrator up: robot %s, arm %s, K_x %s, B_x %s, decoupler %s, scheduling at %g Hz",
            cfg.robot,
            cfg.arm,
            list(cfg.stiffness),
            [round(b, 2) for b in cfg.damping],
            "on" if cfg.decoupler else "off",
            cfg.schedule_rate_hz,
        )
        if cfg.estimate_rate_note is not None:
            log.warning("%s", cfg.estimate_rate_note)
        orch.run()
    except Shutdown:
        pass
    finally:
        if orch is not None:
            write_stats(bus, orch.keys, "orchestrator", orch.snapshot())
            orch.close()
        stop_logging_to_bus(bus_log)
        bus.close()
    return 0
