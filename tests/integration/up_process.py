"""`dic up` as a process, for the tests that kill its parts: start it, SIGKILL one part, wait for its end."""

import json
import signal
import subprocess
import sys
import time

from dicontrol.launch.launcher import free_tcp_endpoint, wait_for_tcp


def start_up(tmp_path, *args):
    """`dic up --listen <free port> --stats-json tmp_path/stats.json ARGS`; its output in tmp_path/up.log.

    Returns (process, router endpoint) once the router listens.
    """
    endpoint = free_tcp_endpoint()
    log = open(tmp_path / "up.log", "w")  # to a file, not a pipe: every part writes there, a full pipe stalls them
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dicontrol.cli.main",
            "up",
            "--listen",
            endpoint,
            "--stats-json",
            str(tmp_path / "stats.json"),
            *args,
        ],
        stdout=log,
        stderr=subprocess.STDOUT,
        text=True,
    )
    wait_for_tcp(endpoint, timeout_s=30.0, proc=proc, what="dic up")  # its router, a child, listens
    return proc, endpoint


def kill_part(endpoint, pattern):
    """SIGKILL the one part of the arm at ``endpoint`` whose command line has ``pattern``; return when (monotonic)."""
    pids = subprocess.run(
        ["pgrep", "-f", f"{pattern} --connect {endpoint}"], capture_output=True, text=True
    ).stdout.split()
    assert len(pids) == 1, pids
    subprocess.run(["kill", "-9", pids[0]], check=True)
    return time.monotonic()


def finish_up(proc, tmp_path, timeout_s=120.0):
    """Wait for `dic up` to end (SIGINT, then SIGKILL, if not); return (exit code, its output, stats or None)."""
    try:
        proc.wait(timeout=timeout_s)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    stats = tmp_path / "stats.json"
    return proc.returncode, (tmp_path / "up.log").read_text(), json.loads(stats.read_text()) if stats.exists() else None
