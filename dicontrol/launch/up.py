"""`dic up` from start to end: launch every part, record if asked, supervise (restarts), stop, and log the
run's summary. The command line parses and calls :func:`run_up`."""

from __future__ import annotations

import json
import logging
import os
import re
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus
from dicontrol.common.errors import BusTimeout, DicError
from dicontrol.common.exit_codes import FAILED
from dicontrol.config.command_defaults import ROS_DOMAIN
from dicontrol.config.pd_loop_choice import choose_pd_loop, usable_cores
from dicontrol.config.system_config import SystemConfig
from dicontrol.launch.client import SystemClient
from dicontrol.launch.import_path import with_import_path
from dicontrol.launch.launcher import describe_exit, launch, wait_for_tcp
from dicontrol.launch.run_summary import summarize
from dicontrol.launch.supervisor import Supervision, supervise
from dicontrol.protocol.keys import Keys
from dicontrol.recording.session import recording_path, start_recording, stop_recording
from dicontrol.runtime.lifecycle import Shutdown, install_signal_handlers, refuse_a_second
from dicontrol.security.access_rules import BRIDGE
from dicontrol.security.profile import config_file

log = logging.getLogger("dic")


@dataclass(frozen=True)
class UpOptions:
    """How `dic up` runs a system (everything but the system's own configuration).

    Attributes:
        endpoint: The router's listen endpoint, e.g. ``tcp/127.0.0.1:7447``; with ``join``, where the router
            already running listens.
        join: Join the router already running at ``endpoint`` (another arm's, or `dic router`'s) instead of
            starting one: several arms on one router, each with its own ``--arm``.
        record: ``--record``: FILE.mcap (every channel) or FILE.npy (the plant's trace), or None.
        live: Port of the live Foxglove WebSocket, or None.
        direct: The parts' hot path peer to peer (False: through the router, ``--via-router``).
        rt_priority: SCHED_FIFO priority of the time-critical parts, or None.
        cpus: CPUs to pin the parts to, or None.
        secure: The secure profile's folder (made there if it holds none), or None: insecure.
        restart: Start a part that dies again (at most MAX_RESTARTS times).
        stats_json: File to write every part's final statistics to, or None.
        ros2: Also run `dic ros2-bridge` on the arm (ROS domain ``ros2_domain``), stopped with it.
    """

    endpoint: str
    join: bool = False
    record: Path | None = None
    live: int | None = None
    direct: bool = True
    rt_priority: int | None = None
    cpus: Any = None
    secure: Path | None = None
    restart: bool = False
    stats_json: Path | None = None
    ros2: bool = False
    ros2_domain: int = ROS_DOMAIN


def warn_if_cores_short(cfg: SystemConfig) -> None:
    """Real time with every joint's loop in its agent needs a core per busy process; say so where there are fewer."""
    cores = usable_cores()
    if cfg.pd_loop == "agent" and choose_pd_loop(cfg.mode, len(cfg.q0), cores)[0] == "drive":  # auto's one rule
        log.warning(
            "up: real time with --pd-loop agent wakes %d processes every %g ms on %d cores: expect late "
            "commands (each a delay on a joint's own loop); --pd-loop drive runs each joint's loop in "
            "its drive and the agents at the decoupler rate",
            len(cfg.q0) + 1,
            1e3 * cfg.dt,
            cores,
        )


def secure_profile(folder: Path, arm: str) -> Path:
    """The secure profile in ``folder``, made there first for ``arm`` if it holds none; DicError if it has no
    credentials for ``arm``."""
    from dicontrol.security.profile import make_profile

    if not (folder / "ca.pem").exists():
        make_profile(folder, arms=(arm,))
        log.info("up: made the secure profile for arm %s in %s (`dic certs`)", arm, folder)
    config_file(folder, arm, "orchestrator")  # the profile has this arm's roles
    return folder


def _start_bridge(endpoint: str, arm: str, domain: int, secure: Path | None) -> subprocess.Popen[bytes]:
    """`dic ros2-bridge` on the arm, a process beside the parts (not one of them: its end stops nothing); with the
    secure profile ``secure``, as its role ros2-bridge."""
    import sys

    log.info("up: the ROS 2 bridge on ROS domain %d (docs/ros2.md)", domain)
    config = [] if secure is None else ["--zenoh-config", str(config_file(secure, arm, BRIDGE))]
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "ros2-bridge",
            "--connect",
            endpoint,
            "--arm",
            arm,
            "--domain",
            str(domain),
            *config,
        ],
        stdin=subprocess.DEVNULL,
        env=with_import_path(dict(os.environ)),
    )


def _stop_bridge(bridge: subprocess.Popen[bytes]) -> None:
    if bridge.poll() is None:
        bridge.terminate()
    try:
        code = bridge.wait(timeout=10)
    except subprocess.TimeoutExpired:
        bridge.kill()
        code = bridge.wait()
    if code != 0:
        log.warning("up: the ROS 2 bridge exited with %s", describe_exit(code))


def _check_router(endpoint: str, arm: str, viewer: Path | None) -> None:
    """Before joining the router at ``endpoint`` (``viewer``: the secure profile's viewer configuration, or None):
    BusTimeout naming it if nothing accepts connections there, DicError if arm ``arm`` already runs on it (its
    orchestrator's or its plant's token is up: its agents would join that arm), as refuse_a_second says."""
    from dicontrol.security.profile import tls_endpoint

    if not re.fullmatch(r"[a-z]+/.+:\d+", endpoint):
        raise DicError(f"up --connect {endpoint!r}: an endpoint is PROTOCOL/HOST:PORT, e.g. tcp/127.0.0.1:7447")
    at = tls_endpoint(endpoint) if viewer is not None else endpoint
    try:
        wait_for_tcp(at, timeout_s=5.0)
    except BusTimeout:
        raise BusTimeout(
            f"up --connect {endpoint}: no router accepts connections there (start one with `dic router --listen "
            f"{endpoint}`, or leave out --connect and dic up starts its own)"
        ) from None
    bus = ZenohBus.open(BusOptions(connect=(at,), config_file=viewer), "up")
    try:
        for role in ("orchestrator", "plant"):  # the parts' own rule, before any part of this arm starts
            refuse_a_second(bus, Keys(arm), role)
    finally:
        bus.close()


def run_up(cfg: SystemConfig, opts: UpOptions) -> int:
    """Run system ``cfg`` until its duration ends, a part dies that is not started again, or a stop signal;
    return the exit status (0: the duration was reached or the run was stopped; 1: a part failed)."""
    warn_if_cores_short(cfg)
    mcap = recording_path(opts.record)
    if opts.join and opts.secure is not None and not (opts.secure / "ca.pem").exists():
        raise DicError(
            f"up --connect --secure: {opts.secure} holds no profile; joining a router needs the one it runs with "
            "(a new one would not be trusted by it)"
        )
    secure = None if opts.secure is None else secure_profile(opts.secure, cfg.arm)
    if opts.ros2 and secure is not None:
        config_file(secure, cfg.arm, BRIDGE)  # a profile made before the bridge had a role: refused, with the way out
    # the recorder and the watcher only read
    viewer = None if secure is None else config_file(secure, cfg.arm, "viewer")
    recordings: list[Any] = []

    def start(at: str) -> None:  # once the router listens, before the other parts start
        if mcap is not None or opts.live:
            recordings.append(start_recording(BusOptions(connect=(at,), config_file=viewer), cfg, mcap, opts.live))

    install_signal_handlers()
    if opts.join:
        _check_router(opts.endpoint, cfg.arm, viewer)
    try:
        system = launch(
            cfg,
            opts.endpoint,
            start_router=not opts.join,
            record=None if mcap is not None else opts.record,
            direct=opts.direct,
            rt_priority=opts.rt_priority,
            cpus=opts.cpus,
            secure=secure,
            after_router=start,
        )
    except BaseException:  # stopped while starting: the recording's session and server must close too
        for rec in recordings:
            stop_recording(rec, set())
        raise
    recording = recordings[0] if recordings else None
    endpoint = system.endpoint
    bridge = _start_bridge(endpoint, cfg.arm, opts.ros2_domain, secure) if opts.ros2 else None
    log.info(
        "up: %s on %s, %d agents, %s%s; Ctrl-C stops",
        cfg.robot,
        endpoint,
        len(cfg.q0),
        cfg.mode,
        f", {len(cfg.impairments)} impairment rule(s), seed {cfg.seed}" if cfg.impairments else "",
    )
    if secure is None:
        log.warning(
            "up: INSECURE profile: any program on this bus can move a joint (fine on a laptop); "
            "`dic up --secure` for TLS, a password per part and the router's access rules"
        )
    else:
        log.info(
            "up: secure profile from %s; tools connect with --connect %s --zenoh-config %s",
            secure,
            endpoint,
            config_file(secure, cfg.arm, "operator").resolve(),
        )
    client: SystemClient | None = None
    try:
        client = SystemClient(
            BusOptions(connect=(endpoint,), config_file=viewer), cfg.arm, len(cfg.q0), watch_state=False
        )
        run = supervise(system, opts.restart)
    except Shutdown:  # while the watcher connected
        run = Supervision(interrupted=True)
    except BaseException:  # the watcher could not connect, or worse: nothing may be left running
        if bridge is not None:
            _stop_bridge(bridge)
        system.stop()
        if recording is not None:
            stop_recording(recording, set())
        raise
    if bridge is not None:
        _stop_bridge(bridge)
    exited = system.exited()
    finished = exited.get("plant") == 0 and not run.interrupted
    early = {n: c for n, c in exited.items() if c != 0 or (n != "plant")}
    codes = system.stop()
    if recording is not None:
        stop_recording(recording, {n for n in system.procs if n != "router"})
    if client is not None:
        _log_summary(client, run, opts.stats_json)
    if early and not run.interrupted:
        which = ", ".join(f"{n} ({describe_exit(c)})" for n, c in sorted(early.items()))
        hint = "" if opts.restart else "; `dic up --restart` starts a part that dies again"
        log.error("up: %s exited on its own; everything was stopped%s", which, hint)
        return FAILED
    bad = {n: c for n, c in codes.items() if c != 0}
    if bad:
        log.error("parts failed: %s", bad)
        return FAILED
    log.info("down: %s", "duration reached" if finished else "stopped")
    return 0


def _log_summary(client: SystemClient, run: Supervision, stats_json: Path | None) -> None:
    """Log the parts' final statistics (and write them to ``stats_json``), then close the watcher."""
    stats = dict(client.final_stats)
    client.close()
    stats["up"] = {"restarts": run.restarts, "deaths": run.deaths}
    for line in summarize(stats):
        log.info("%s", line)
    if run.restarts:
        log.info("restarts: %s", run.restarts)
    if stats_json is not None:
        stats_json.write_text(json.dumps(stats, indent=2, sort_keys=True))
        log.info("statistics of %d parts in %s", len(stats) - 1, stats_json)
