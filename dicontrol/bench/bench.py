"""`dic bench`: rate of the distributed lockstep loop (plant + one process per joint over Zenoh)."""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

from dicontrol.bench.hops import breakdown, load, realtime_breakdown
from dicontrol.bus.zenoh_bus import BusOptions
from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import BENCH_STEPS
from dicontrol.config.system_config import SystemConfig
from dicontrol.launch.client import SystemClient
from dicontrol.launch.launcher import free_tcp_endpoint, launch
from dicontrol.protocol.part_stats import late_share_of
from dicontrol.runtime.hop_trace import ENV


def run_bench(
    cfg: SystemConfig,
    steps: int = BENCH_STEPS,
    json_path: Path | None = None,
    direct: bool = True,
    hops: bool = False,
    floor: bool = False,
) -> dict[str, Any]:
    """Run ``steps`` lockstep steps on a fresh system; the plant times every step.

    Also runs the same configuration in one process without the bus, right
    after, and reports the ratio of the two rates. With ``hops`` every part
    marks each hop of a step and the result has their breakdown (dicontrol/bench/hops.py).
    With ``floor`` the bare Zenoh loop of the arm's shape runs right after too (dicontrol/bench/floor.py):
    ``floor_steps_per_s`` and ``floor_over_steps``, how many of the floor's steps fit in one of ours.
    """
    if steps < 100:
        raise DicError(f"--steps must be at least 100, got {steps}")
    cfg = replace(cfg, duration_s=steps / cfg.rate_hz)
    endpoint = free_tcp_endpoint()
    log_path = Path(tempfile.mkstemp(prefix="dic-bench-", suffix=".log")[1])
    print(f"bench: {cfg.robot}, {steps} steps, log {log_path}", file=sys.stderr, flush=True)
    trace_dir = Path(tempfile.mkdtemp(prefix="dic-hops-")) if hops else None
    extra_env = {ENV: str(trace_dir)} if trace_dir is not None else None
    system = launch(cfg, endpoint, log_path=log_path, direct=direct, extra_env=extra_env)
    try:
        with SystemClient(BusOptions(connect=(endpoint,)), cfg.arm, len(cfg.q0), watch_state=False) as client:

            def check() -> None:
                if system.failed():
                    raise DicError(f"parts failed during the benchmark: {system.failed()}; see {log_path}")

            status = client.wait_finished(60.0 + steps / 200.0, check)
    finally:
        codes = system.stop()
    if any(codes.values()):
        raise DicError(f"parts failed during the benchmark: {codes}; see {log_path}")
    result = {
        "robot": cfg.robot,
        "joints": len(cfg.q0),
        "mode": cfg.mode,
        "steps": status["steps"],
        "topology": "direct" if direct else "via-router",
        "steps_per_s": status["steps_per_s"],
        "step_p50_us": status["step_p50_us"],
        "step_p99_us": status["step_p99_us"],
        "late_commands": status.get("late_commands"),
        "command_periods": status.get("command_periods"),
        "pd_loop": cfg.pd_loop,
        "zenoh_runtime": status.get("zenoh_runtime"),
        # a safe stop (an arm that went unstable): every step after it integrated a braked arm, commands unapplied,
        # so the rates measure that arm, not the loop's
        "safe_stop": status.get("safe_stop"),
        # the fraction of (joint, command period) pairs integrated with a held command: real-time lateness
        "late_fraction": late_share_of(status.get("late_commands"), status.get("command_periods")),
        # real time: the share of the plant's ticks it woke a whole period late for (then caught up)
        "deadline_share": (status.get("loop") or {}).get("deadline_misses", 0) / max(1, status["steps"])
        if cfg.mode == "realtime"
        else None,
    }
    if trace_dir is not None:
        traces = load(trace_dir, len(cfg.q0))
        skip = min(200, steps // 10)
        result["hops"] = realtime_breakdown(*traces, skip) if cfg.mode == "realtime" else breakdown(*traces, skip)
        shutil.rmtree(trace_dir, ignore_errors=True)
    if floor:
        from dicontrol.bench.floor import run_floor

        result.update(run_floor(len(cfg.q0), steps))
        result["floor_over_steps"] = result["floor_steps_per_s"] / result["steps_per_s"]
    result["local_steps_per_s"] = local_steps_per_s(cfg, steps)
    result["distributed_over_local"] = result["steps_per_s"] / result["local_steps_per_s"]
    if json_path is not None:
        json_path.write_text(json.dumps(result, indent=2))
    return result


def local_steps_per_s(cfg: SystemConfig, steps: int) -> float:
    """The same system in one process (the real parts on the in-memory bus), for the side-by-side ratio."""
    import time

    from dicontrol.launch.in_process import InProcessSystem

    # The in-process run has no wall clock: in real-time mode the reference is the same system in lockstep.
    system = InProcessSystem(replace(cfg, duration_s=None, mode="lockstep"))
    t0 = time.perf_counter()
    system.run(steps)
    return steps / (time.perf_counter() - t0)
