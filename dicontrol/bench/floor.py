"""`dic bench --floor`: the bare Zenoh loop of an arm's shape, the floor the agent split can approach.

One process puts a step's message to each of N processes and waits until every one has answered; each
of the N answers at once. No control law, no physics, no decoding: only what a lockstep step of
``--pd-loop agent`` cannot do without (N puts out, N answers in, every process woken), through the same
bus layer (ZenohBus, one Zenoh worker thread, the parts' scheduling) on the same topology (the loop's
processes are Zenoh peers with direct links, the driver listening, the others connecting to it).

    python -m dicontrol.bench.floor drive --joints N --steps S --listen EP    (prints a JSON line)
    python -m dicontrol.bench.floor echo --joint I --connect EP
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from typing import Any

import numpy as np

from dicontrol.bench.floor_bus import first_round, floor_bus, missing
from dicontrol.common.errors import DicError
from dicontrol.launch.import_path import with_import_path

KEY = "dic-floor"


def echo(joint: int, endpoint: str) -> None:
    """Answer every message on dic-floor/<joint>/out with its stamp on dic-floor/<joint>/in, until killed."""
    bus = floor_bus(f"echo{joint}", (endpoint,), ())
    pub = bus.publisher(f"{KEY}/{joint}/in")
    last = [-1]

    def on_out(msg: Any) -> bool:
        last[0] = msg.stamp
        return True

    bus.subscribe(f"{KEY}/{joint}/out", on_out, hot=True)
    while True:
        bus.wait_hot()
        pub.put(b"\x00" * 32, stamp=last[0])


def drive(joints: int, steps: int, endpoint: str) -> dict[str, Any]:
    """Run ``steps`` round trips to ``joints`` echo processes; return the rate and the step times."""
    bus = floor_bus("floor", (), (endpoint,))
    pubs = [bus.publisher(f"{KEY}/{i}/out") for i in range(joints)]
    bus.subscribe(f"{KEY}/*/in", lambda msg: True, hot=True)
    keys = [f"{KEY}/{i}/in" for i in range(joints)]
    first_round(bus, pubs, keys, "floor: echo processes")
    times = []
    warm = min(200, steps // 10)
    for k in range(1, steps + warm + 1):
        start = time.perf_counter()
        payload = b"\x00" * 48
        for pub in pubs:
            pub.put(payload, stamp=k)
        while missing(bus, keys, k):
            bus.wait_hot()
        if k >= warm:
            times.append(time.perf_counter() - start)
    t = np.array(times)
    return {
        "joints": joints,
        "steps": steps,
        "floor_steps_per_s": len(t) / float(t.sum()),
        "floor_step_p50_us": float(np.percentile(t, 50) * 1e6),
        "floor_step_p99_us": float(np.percentile(t, 99) * 1e6),
    }


def run_floor(joints: int, steps: int) -> dict[str, Any]:
    """Launch the driver and ``joints`` echo processes on loopback; return the driver's result."""
    from dicontrol.launch.launcher import free_tcp_endpoint

    endpoint = free_tcp_endpoint()
    env = with_import_path(dict(os.environ))
    base = [sys.executable, "-m", "dicontrol.bench.floor"]
    driver = subprocess.Popen(
        [*base, "drive", "--joints", str(joints), "--steps", str(steps), "--listen", endpoint],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    echoes: list[subprocess.Popen[str]] = []
    try:
        time.sleep(0.3)  # the driver listens before the echoes connect (they retry, but that costs seconds)
        echoes = [
            subprocess.Popen(
                [*base, "echo", "--joint", str(i), "--connect", endpoint],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
                env=env,
            )
            for i in range(joints)
        ]
        out, err = driver.communicate(timeout=120.0 + steps / 100.0)
    finally:
        for p in echoes:
            p.kill()
            p.wait()
        if driver.poll() is None:
            driver.kill()
            driver.wait()
    if driver.returncode != 0:
        raise DicError(f"the floor loop failed ({driver.returncode}): {err[-1500:]}")
    return dict(json.loads(out.strip().splitlines()[-1]))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m dicontrol.bench.floor", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="role", required=True)
    d = sub.add_parser("drive")
    d.add_argument("--joints", type=int, required=True)
    d.add_argument("--steps", type=int, required=True)
    d.add_argument("--listen", required=True)
    e = sub.add_parser("echo")
    e.add_argument("--joint", type=int, required=True)
    e.add_argument("--connect", required=True)
    args = p.parse_args(argv)
    if args.role == "drive":
        print(json.dumps(drive(args.joints, args.steps, args.listen)), flush=True)
    else:
        echo(args.joint, args.connect)
    return 0


if __name__ == "__main__":
    sys.exit(main())
