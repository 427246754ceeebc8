"""The bare floor of the drive split's message pattern, all-to-all: what one agent cannot do without a period.

A driver process (the plant's place) puts, every decoupler period, one sensing to each of N peer processes
(the agents' places); each peer, on its sensing, takes the N - 1 angles its peers put since (each a delivery
to Python through the same bus layer, ZenohBus, as the agents'), then puts one command and its own angle, as an
agent with its PD in the drive does. No control law, no physics, no decoding. Every process is a Zenoh peer
with direct links (each listens, and connects to the driver and to the peers started before it), as
``dic up`` starts the parts. Each peer reports the CPU time it used per period and the deliveries it took.

    python -m dicontrol.bench.peer_floor drive --joints N --periods P --rate HZ --listen EP
    python -m dicontrol.bench.peer_floor peer --joint I --joints N --periods P --listen EP --connect EP,...
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from typing import Any

from dicontrol.bench.floor_bus import first_round, floor_bus, missing
from dicontrol.common.errors import DicError
from dicontrol.launch.import_path import with_import_path

KEY = "dic-peer-floor"
WARM_PERIODS = 50  # periods left out of the CPU count: connections settling, first allocations


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def peer(joint: int, joints: int, periods: int, listen: str, connect: tuple[str, ...]) -> dict[str, Any]:
    """Agent ``joint``'s place for ``periods`` periods; its CPU [s] and the angles it took after the warm-up."""
    bus = floor_bus(f"peer{joint}", connect, (listen,))
    pub_cmd = bus.publisher(f"{KEY}/{joint}/cmd")
    pub_angle = bus.publisher(f"{KEY}/{joint}/angle")
    angles = [0]
    sensed = [-1]

    def on_angle(msg: Any) -> bool:
        angles[0] += 1
        return True

    def on_sense(msg: Any) -> bool:
        sensed[0] = msg.stamp if msg.stamp is not None else -1
        return True

    for j in range(joints):
        if j != joint:
            bus.subscribe(f"{KEY}/{j}/angle", on_angle)
    bus.subscribe(f"{KEY}/{joint}/sense", on_sense, hot=True)
    payload = b"\x00" * 40
    cpu0 = angles0 = None
    first = None  # the period the count began at
    while True:
        bus.wait_hot()  # the sensing, and every angle queued before it
        k = sensed[0]
        if k >= WARM_PERIODS and cpu0 is None:
            cpu0, angles0, first = _cpu_s(), angles[0], k
        pub_cmd.put(payload, stamp=k)
        pub_angle.put(payload, stamp=k)
        if k >= periods:
            break
    cpu1 = _cpu_s()
    time.sleep(0.2)  # the last angles reach the peers before this session closes
    bus.close()
    if cpu0 is None or angles0 is None or first is None or first >= periods:
        raise DicError(f"floor peer {joint}: no period past the warm-up ({WARM_PERIODS}) was counted")
    return {"joint": joint, "periods": periods - first, "cpu_s": cpu1 - cpu0, "angles": angles[0] - angles0}


def drive(joints: int, periods: int, rate_hz: float, listen: str) -> dict[str, Any]:
    """Put a sensing to every peer each period at ``rate_hz`` [Hz]; the periods whose commands came late."""
    bus = floor_bus("floor-driver", (), (listen,))
    pubs = [bus.publisher(f"{KEY}/{i}/sense") for i in range(joints)]
    bus.subscribe(f"{KEY}/*/cmd", lambda msg: True, hot=True)
    keys = [f"{KEY}/{i}/cmd" for i in range(joints)]
    first_round(bus, pubs, keys, "peer floor: peers")
    period = 1.0 / rate_hz
    late = 0
    start = time.monotonic()
    payload = b"\x00" * 60
    for k in range(1, periods + 1):
        due = start + k * period
        time.sleep(max(0.0, due - time.monotonic()))
        bus.poll()
        if missing(bus, keys, k - 1):  # a peer's command of the period before has not come by this period's start
            late += 1
        for pub in pubs:
            pub.put(payload, stamp=k)
    end = time.monotonic() + 5.0
    while missing(bus, keys, periods) and time.monotonic() < end:
        bus.wait_hot()
    bus.close()
    return {"joints": joints, "periods": periods, "late_periods": late}


def run_peer_floor(joints: int, seconds: float, rate_hz: float) -> dict[str, Any]:
    """Launch the driver and ``joints`` peers on loopback for ``seconds`` of periods at ``rate_hz``; return the
    mean CPU per peer per period [ms], the deliveries per period each took, and the driver's late periods."""
    from dicontrol.launch.launcher import free_tcp_endpoint

    periods = WARM_PERIODS + max(10, round(seconds * rate_hz))
    env = with_import_path(dict(os.environ))
    base = [sys.executable, "-m", "dicontrol.bench.peer_floor"]
    driver_at = free_tcp_endpoint()
    driver = subprocess.Popen(
        [
            *base,
            "drive",
            "--joints",
            str(joints),
            "--periods",
            str(periods),
            "--rate",
            str(rate_hz),
            "--listen",
            driver_at,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    peers: list[subprocess.Popen[str]] = []
    try:
        time.sleep(0.3)  # the driver listens before the peers connect
        endpoints = [driver_at]
        for i in range(joints):
            own = free_tcp_endpoint()
            peers.append(
                subprocess.Popen(
                    [
                        *base,
                        "peer",
                        "--joint",
                        str(i),
                        "--joints",
                        str(joints),
                        "--periods",
                        str(periods),
                        "--listen",
                        own,
                        "--connect",
                        ",".join(endpoints),
                    ],
                    stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE,
                    text=True,
                    env=env,
                )
            )
            endpoints.append(own)
        timeout = 90.0 + periods / rate_hz
        out, err = driver.communicate(timeout=timeout)
        results = []
        for p in peers:
            p_out, p_err = p.communicate(timeout=30.0)
            if p.returncode != 0:
                raise DicError(f"a floor peer failed ({p.returncode}): {p_err[-1500:]}")
            results.append(json.loads(p_out.strip().splitlines()[-1]))
    finally:
        for p in [*peers, driver]:
            if p.poll() is None:
                p.kill()
                p.wait()
    if driver.returncode != 0:
        raise DicError(f"the floor driver failed ({driver.returncode}): {err[-1500:]}")
    drove = json.loads(out.strip().splitlines()[-1])
    cpu = [1e3 * r["cpu_s"] / r["periods"] for r in results]
    return {
        "joints": joints,
        "rate_hz": rate_hz,
        "periods": results[0]["periods"],
        "cpu_ms_per_period": sum(cpu) / len(cpu),
        "cpu_ms_per_period_each": cpu,
        "angles_per_period": sum(r["angles"] for r in results) / len(results) / results[0]["periods"],
        "late_periods": drove["late_periods"],
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m dicontrol.bench.peer_floor", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="role", required=True)
    d = sub.add_parser("drive")
    d.add_argument("--joints", type=int, required=True)
    d.add_argument("--periods", type=int, required=True)
    d.add_argument("--rate", type=float, required=True)
    d.add_argument("--listen", required=True)
    e = sub.add_parser("peer")
    e.add_argument("--joint", type=int, required=True)
    e.add_argument("--joints", type=int, required=True)
    e.add_argument("--periods", type=int, required=True)
    e.add_argument("--listen", required=True)
    e.add_argument("--connect", required=True)
    args = p.parse_args(argv)
    if args.role == "drive":
        print(json.dumps(drive(args.joints, args.periods, args.rate, args.listen)), flush=True)
    else:
        result = peer(args.joint, args.joints, args.periods, args.listen, tuple(args.connect.split(",")))
        print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
