"""`dic agent --joint I`: one joint's agent as an OS process on Zenoh."""

from __future__ import annotations

import logging

from dicontrol.bus.impaired_bus import impaired_for
from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus, use_one_worker_thread
from dicontrol.protocol.keys import Keys
from dicontrol.runtime.bus_log import log_to_bus, stop_logging_to_bus
from dicontrol.runtime.hop_trace import HopTrace
from dicontrol.runtime.lifecycle import Shutdown, fetch_config, install_signal_handlers, write_stats
from dicontrol.runtime.scheduling import apply_scheduling
from joint_agent.agent_part import AgentPart
from joint_agent.drivers import run_lockstep, run_realtime, wait_for_peers

log = logging.getLogger("dic.agent")


def main(
    opts: BusOptions,
    arm: str,
    joint: int,
    config_timeout_s: float = 60.0,
    rt_priority: int | None = None,
    cpus: tuple[int, ...] | None = None,
) -> int:
    """Run agent ``joint`` until SIGINT/SIGTERM. Returns the process exit code."""
    install_signal_handlers()
    part = f"agent{joint}"
    # Before the session opens: the transport's threads are created with it and inherit the policy.
    scheduling = apply_scheduling(part, rt_priority, cpus)
    zenoh_runtime = use_one_worker_thread()
    raw = ZenohBus.open(opts, part)
    bus_log = log_to_bus(raw, Keys(arm), part)
    agent: AgentPart | None = None
    trace = HopTrace.from_env(part)
    try:
        cfg = fetch_config(raw, Keys(arm), config_timeout_s, part)
        bus = impaired_for(raw, cfg, part)
        agent = AgentPart(bus, cfg, joint)
        agent.extra_stats.update(scheduling=scheduling, zenoh_runtime=zenoh_runtime)
        agent.fetch_rows()
        agent.announce()  # after its rows: the plant and the peers see it ready to compute
        log.info(
            "agent %d up: robot %s, %s, %g Hz control, %g Hz decoupler",
            joint,
            cfg.robot,
            cfg.mode,
            cfg.rate_hz,
            cfg.decoupler_rate_hz,
        )
        wait_for_peers(agent, timeout_s=60.0)
        if cfg.mode == "realtime":
            run_realtime(agent, trace)
        else:
            run_lockstep(agent, trace)
    except Shutdown:
        pass
    finally:
        if agent is not None:
            log.info(
                "agent %d down after %d steps (%d held); rejected %s",
                joint,
                agent.steps,
                agent.held_commands,
                dict(agent.rejections.counts) or "nothing",
            )
            write_stats(raw, Keys(arm), part, agent.snapshot())
            trace.save()
            agent.close()
        stop_logging_to_bus(bus_log)
        raw.close()
    return 0
