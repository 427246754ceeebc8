"""`dic plant`: the simulated arm as an OS process on Zenoh."""

from __future__ import annotations

import logging
import time
from pathlib import Path

from dicontrol.bus.impaired_bus import impaired_for
from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus, use_one_worker_thread
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.wire import encode_map
from dicontrol.runtime.bus_log import log_to_bus, stop_logging_to_bus
from dicontrol.runtime.hop_trace import HopTrace
from dicontrol.runtime.lifecycle import (
    Shutdown,
    fetch_config,
    install_signal_handlers,
    refuse_a_second,
    write_stats,
)
from dicontrol.runtime.scheduling import apply_scheduling
from plant.drivers import resume_if_running, run_lockstep, run_realtime, wait_for_agents
from plant.plant_part import PlantPart

log = logging.getLogger("dic.plant")


def main(
    opts: BusOptions,
    arm: str,
    record: Path | None = None,
    config_timeout_s: float = 60.0,
    rt_priority: int | None = None,
    cpus: tuple[int, ...] | None = None,
) -> int:
    """Run the plant until its duration ends or SIGINT/SIGTERM. Returns the exit code."""
    install_signal_handlers()
    # Before the session opens: the transport's threads are created with it and inherit the policy.
    scheduling = apply_scheduling("plant", rt_priority, cpus)
    zenoh_runtime = use_one_worker_thread()
    raw = ZenohBus.open(opts, "plant")
    plant: PlantPart | None = None
    trace = HopTrace.from_env("plant")
    keys = Keys(arm)
    bus_log = log_to_bus(raw, keys, "plant")
    status_pub = raw.publisher(keys.plant_status)
    try:
        refuse_a_second(raw, keys, "plant")
        cfg = fetch_config(raw, keys, config_timeout_s, "plant")
        plant = PlantPart(impaired_for(raw, cfg, "plant"), cfg, record)
        plant.extra_stats.update(scheduling=scheduling, zenoh_runtime=zenoh_runtime)
        log.info(
            "plant up: robot %s, %s, %g Hz control, %g Hz physics, duration %s",
            cfg.robot,
            cfg.mode,
            cfg.rate_hz,
            cfg.physics_rate_hz,
            "unlimited" if cfg.duration_s is None else f"{cfg.duration_s} s",
        )
        wait_for_agents(plant, timeout_s=config_timeout_s)
        plant.extra_stats.update(resumed_at=resume_if_running(plant))
        result = run_realtime(plant, trace) if cfg.mode == "realtime" else run_lockstep(plant, trace)
        log.info(
            "plant finished: %d steps in %.2f s wall, %.0f steps/s, p50 %.0f us, p99 %.0f us, late commands %s",
            result["steps"],
            result["wall_s"],
            result["steps_per_s"] or 0,
            result["step_p50_us"],
            result["step_p99_us"],
            result["late_commands"],
        )
        status_pub.put(encode_map(result))
        time.sleep(0.2)  # let the status reach subscribers before the session closes
    except Shutdown:
        pass
    finally:
        if plant is not None:
            plant.save_record()
            trace.save()
            write_stats(raw, keys, "plant", plant.snapshot())
            plant.close()
        status_pub.undeclare()
        stop_logging_to_bus(bus_log)
        raw.close()
    return 0
