"""`dic bench`: rate of the distributed lockstep loop (plant + one process per joint over Zenoh)."""

from __future__ import annotations

import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path
from typing import Any

from bus.zenoh_bus import BusOptions
from dic_common.config import SystemConfig
from dic_common.errors import DicError
from launching.client import SystemClient
from launching.launcher import free_tcp_endpoint, launch


def run_bench(cfg: SystemConfig, steps: int, json_path: Path | None = None, direct: bool = True) -> dict[str, Any]:
    """Run ``steps`` lockstep steps on a fresh system; the plant times every step.

    Also runs the same configuration in one process without the bus, right
    after, and reports the ratio of the two rates.
    """
    if steps < 100:
        raise DicError(f"--steps must be at least 100, got {steps}")
    cfg = replace(cfg, duration_s=steps / cfg.rate_hz)
    endpoint = free_tcp_endpoint()
    log_path = Path(tempfile.mkstemp(prefix="dic-bench-", suffix=".log")[1])
    print(f"bench: {cfg.robot}, {steps} steps, log {log_path}", file=sys.stderr, flush=True)
    system = launch(cfg, endpoint, log_path=log_path, direct=direct)
    try:
        with SystemClient(BusOptions(connect=(endpoint,)), cfg.arm, len(cfg.q0)) as client:
            status = client.wait_finished(timeout_s=60.0 + steps / 200.0)
    finally:
        codes = system.stop()
    if any(codes.values()):
        raise DicError(f"parts failed during the benchmark: {codes}; see {log_path}")
    result = {
        "robot": cfg.robot, "joints": len(cfg.q0), "mode": cfg.mode, "steps": status["steps"],
        "topology": "direct" if direct else "via-router",
        "steps_per_s": status["steps_per_s"], "step_p50_us": status["step_p50_us"],
        "step_p99_us": status["step_p99_us"],
    }
    result["local_steps_per_s"] = local_steps_per_s(cfg, steps)
    result["distributed_over_local"] = result["steps_per_s"] / result["local_steps_per_s"]
    if json_path is not None:
        json_path.write_text(json.dumps(result, indent=2))
    return result


def local_steps_per_s(cfg: SystemConfig, steps: int) -> float:
    """The same system in one process (the real parts on the in-memory bus), for the side-by-side ratio."""
    import time

    from launching.in_process import InProcessSystem

    system = InProcessSystem(replace(cfg, duration_s=None))
    t0 = time.perf_counter()
    system.run(steps)
    return steps / (time.perf_counter() - t0)
