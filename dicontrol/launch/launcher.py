"""Start router, orchestrator, plant and one agent per joint, each its own OS process.

Used by `dic up`, the experiments and the benchmark. Every child runs the
`dic` command line (``python -m dicontrol.cli.main``); the resolved
configuration goes to the orchestrator, which serves it to the others.
"""

from __future__ import annotations

import errno
import json
import logging
import os
import random
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from dicontrol.common.errors import BusTimeout, DicError
from dicontrol.config.environment import ENVIRONMENT
from dicontrol.config.system_config import SystemConfig
from dicontrol.launch.import_path import with_import_path
from dicontrol.runtime.lifecycle import SUPERVISED_ENV

log = logging.getLogger("dic.launcher")

STOP_GRACE_S = 5.0


EPHEMERAL_RANGE_FILE = Path("/proc/sys/net/ipv4/ip_local_port_range")
LOWEST_PORT = 10000  # the ports handed out are at or above it, and outside the kernel's ephemeral range
HIGHEST_PORT = 65535
_handed_out: set[int] = set()  # by this process: never handed out twice
_draw = random.Random()  # its own generator: a test seeding `random` does not make two processes draw alike


def _ephemeral_range() -> tuple[int, int]:
    """The ports the kernel gives outgoing connections, both ends included (Linux's default where unreadable)."""
    try:
        low, high = (int(v) for v in EPHEMERAL_RANGE_FILE.read_text().split()[:2])
        return low, high
    except (OSError, ValueError):
        return 32768, 60999


def _candidate_ports() -> list[range]:
    """The ports to draw from: LOWEST_PORT to HIGHEST_PORT, less the ephemeral range (may be empty)."""
    low, high = _ephemeral_range()
    return [r for r in (range(LOWEST_PORT, low), range(max(LOWEST_PORT, high + 1), HIGHEST_PORT + 1)) if len(r)]


def _draw_port() -> int:
    """A port drawn uniformly from ``_candidate_ports()``; 0 (the kernel picks) where that is empty."""
    ranges = _candidate_ports()
    i = _draw.randrange(sum(len(r) for r in ranges)) if ranges else -1
    for r in ranges:
        if i < len(r):
            return r[i]
        i -= len(r)
    return 0


def free_tcp_endpoints(n: int, host: str = "127.0.0.1") -> list[str]:
    """``n`` distinct ``tcp/HOST:PORT`` endpoints, each on a port free right now (tests, parallel runs).

    The ports are drawn at random outside the kernel's ephemeral range, which outgoing connections
    take theirs from: a part started a moment later finds its port still free, whatever connections
    the parts started before it made meanwhile. All ``n`` are held bound while they are drawn, and
    this process never hands out one port twice (the kernel, asked for a free port twice, may give
    the same one both times: two agents were once told to listen on one port). Another process
    choosing ports the same way may still draw the same port before it is bound (about 1 in 40,000).
    ``host`` is an IPv4 or IPv6 address (``::1``, written ``[::1]`` in the endpoint).
    """
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    if not _candidate_ports():
        log.warning(
            "the kernel's ephemeral port range %s covers every port from %d: ports are the kernel's "
            "choice, which an outgoing connection may take before the part binds it",
            _ephemeral_range(),
            LOWEST_PORT,
        )
    held: list[socket.socket] = []
    try:
        for _ in range(200 * n):
            if len(held) == n:
                break
            port = _draw_port()
            if port in _handed_out:
                continue
            s = socket.socket(family)
            try:
                s.bind((host, port))
            except OSError as exc:
                s.close()
                if exc.errno in (errno.EADDRINUSE, errno.EACCES):  # taken, or privileged: draw again
                    continue
                raise DicError(f"cannot bind a TCP port on {host}: {exc}") from None
            port = s.getsockname()[1]
            if port in _handed_out:
                s.close()
                continue
            held.append(s)
            _handed_out.add(port)
        if len(held) < n:
            raise DicError(f"found only {len(held)} of {n} free TCP ports on {host} in {_candidate_ports()}")
        shown = f"[{host}]" if family == socket.AF_INET6 else host
        return [f"tcp/{shown}:{s.getsockname()[1]}" for s in held]
    finally:
        for s in held:
            s.close()


def free_tcp_endpoint() -> str:
    """A ``tcp/127.0.0.1:PORT`` endpoint on a port free right now (see ``free_tcp_endpoints``)."""
    return free_tcp_endpoints(1)[0]


def _family(pid: int) -> list[int]:
    """``pid`` and its descendants, from the parent of every process in /proc."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])  # after "pid (comm) state"
        except (OSError, ValueError, IndexError):  # gone meanwhile
            continue
        children.setdefault(ppid, []).append(int(stat.parent.name))
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        found.append(p)
        todo += children.get(p, [])
    return found


def _listens(pid: int, port: int) -> bool | None:
    """Whether process ``pid`` or a descendant listens on TCP ``port``; None where /proc cannot tell."""
    inodes: set[str] = set()
    try:
        for table in (Path("/proc/net/tcp"), Path("/proc/net/tcp6")):
            if not table.exists():
                continue
            for line in table.read_text().splitlines()[1:]:
                f = line.split()  # sl local_address rem_address st ... inode (the tenth)
                if len(f) > 9 and f[3] == "0A" and int(f[1].rsplit(":", 1)[1], 16) == port:  # 0A: LISTEN
                    inodes.add(f"socket:[{f[9]}]")
        os.listdir(f"/proc/{pid}/fd")  # readable at all?
    except (OSError, ValueError):
        return None
    if not inodes:
        return False
    for p in _family(pid):
        try:
            fds = os.listdir(f"/proc/{p}/fd")
        except OSError:  # gone meanwhile, or not ours
            continue
        for fd in fds:
            try:
                if os.readlink(f"/proc/{p}/fd/{fd}") in inodes:
                    return True
            except OSError:  # closed meanwhile
                continue
    return False


def wait_for_tcp(
    endpoint: str, timeout_s: float, proc: subprocess.Popen[Any] | None = None, what: str = "the router"
) -> None:
    """Wait until ``tcp/HOST:PORT`` accepts connections; with ``proc``, until it or a child listens there.

    With ``proc`` a process that exits first fails the wait at once, naming ``what`` and how it
    exited; where /proc shows sockets, a port that another process holds does not count (the wait
    goes on until ``proc`` listens, exits, or the time is up). Without /proc, anything accepting
    connections there ends the wait.
    """
    host, port_text = endpoint.split("/", 1)[1].rsplit(":", 1)
    port = int(port_text)
    deadline = time.monotonic() + timeout_s

    def listening() -> bool:
        if proc is not None:
            mine = _listens(proc.pid, port)
            if mine is not None:
                return mine
        try:
            with socket.create_connection((host.strip("[]"), port), timeout=0.5):
                return True
        except OSError:
            return False

    while True:
        if proc is not None and proc.poll() is not None:
            raise DicError(f"{what} exited ({describe_exit(proc.returncode)}) instead of listening on {endpoint}")
        if listening():
            return
        if time.monotonic() > deadline:
            raise BusTimeout(f"{what} did not start listening on {endpoint} within {timeout_s:.0f} s")
        time.sleep(0.05)


def _dic(*args: str) -> list[str]:
    return [sys.executable, "-m", "dicontrol.cli.main", *args]


@dataclass
class System:
    """The running processes of one arm, by name, and how each was started (so it can be started again)."""

    endpoint: str
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)
    log_file: IO[bytes] | None = None
    argv: dict[str, list[str]] = field(default_factory=dict)
    env: dict[str, str] = field(default_factory=dict)

    def spawn(self, name: str, argv: list[str]) -> None:
        """Start part ``name`` with ``argv`` (its output to the log file, if any)."""
        self.argv[name] = argv
        out = self.log_file
        self.procs[name] = subprocess.Popen(
            argv, stdout=out, stderr=subprocess.STDOUT if out else None, env=self.env, stdin=subprocess.DEVNULL
        )

    def restart(self, name: str) -> None:
        """Start part ``name`` again, as it was started (its old process must have exited)."""
        if self.procs[name].poll() is None:
            raise RuntimeError(f"{name} is still running")
        self.spawn(name, self.argv[name])

    def failed(self) -> dict[str, int]:
        """Parts that have exited with a non-zero code."""
        return {name: p.returncode for name, p in self.procs.items() if p.poll() is not None and p.returncode != 0}

    def exited(self) -> dict[str, int]:
        return {name: p.returncode for name, p in self.procs.items() if p.poll() is not None}

    def stop(self) -> dict[str, int]:
        """SIGTERM every part (router last), SIGKILL what has not exited after a grace period."""
        order = [n for n in self.procs if n != "router"] + (["router"] if "router" in self.procs else [])
        for group in (order[:-1], order[-1:]) if "router" in self.procs else (order,):
            for name in group:
                if self.procs[name].poll() is None:
                    self.procs[name].send_signal(signal.SIGTERM)
            deadline = time.monotonic() + STOP_GRACE_S
            for name in group:
                p = self.procs[name]
                try:
                    p.wait(timeout=max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    log.warning("%s did not stop within %.0f s of SIGTERM; killing it", name, STOP_GRACE_S)
                    p.kill()
                    p.wait()
        if self.log_file is not None:
            self.log_file.close()
        return {name: p.returncode for name, p in self.procs.items()}


def describe_exit(code: int) -> str:
    """'exit code 3' or 'killed by SIGKILL' for a Popen return code."""
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


def part_environment(extra_env: dict[str, str] | None = None) -> dict[str, str]:
    """The environment every launched part runs in: this process's, less the container variables, plus
    ``extra_env``, the import path of the installed packages and the settings below."""
    # The parts get their endpoints, arm and Zenoh files from here, never from a container's variables.
    env = {k: v for k, v in os.environ.items() if k not in ENVIRONMENT.values()} | (extra_env or {})
    env.setdefault("PYTHONUNBUFFERED", "1")
    # The parts never draw: without MuJoCo's OpenGL bindings its import takes 0.32 s instead of 0.47 s here,
    # paid by every part of every launch.
    env.setdefault("MUJOCO_GL", "disable")
    # A terminal's Ctrl-C reaches the whole process group: the parts leave SIGINT to their supervisor, which
    # stops them in order (the router last, so that every part's final statistics still get through).
    env[SUPERVISED_ENV] = str(os.getpid())
    return with_import_path(env)


def launch(
    cfg: SystemConfig,
    endpoint: str,
    log_path: Path | None = None,
    record: Path | None = None,
    start_router: bool = True,
    direct: bool = True,
    rt_priority: int | None = None,
    cpus: tuple[int, ...] | None = None,
    extra_env: dict[str, str] | None = None,
    secure: Path | None = None,
    after_router: Callable[[str], None] | None = None,
) -> System:
    """Start every part of the system for ``cfg``; the router listens on ``endpoint``.

    With ``secure`` (a folder made by `dic certs`) every part reaches the router over TLS with its
    own certificate, user name and password (``--zenoh-config DIR/<arm>/<role>.json5``), the router
    enforcing the access rules; every link then goes through the router (``direct`` is ignored:
    the rules are enforced there, not on direct links between peers).

    ``after_router(endpoint)`` is called once the router listens, before any other part starts (a
    recorder that must hear every part from its first line).

    With ``direct`` the plant and the agents are Zenoh peers in a full mesh:
    each listens on a loopback port of its own and connects to those started
    before it, so the per-step sense/cmd traffic and the peers' angles skip the
    router (two hops a step instead of four; measured about 1.8x the lockstep
    rate with a trivial control law here). Clients (orchestrator, tools) still
    reach everything through the router.
    """
    out: IO[bytes] | None = open(log_path, "ab") if log_path is not None else None
    env = part_environment(extra_env)
    system = System(endpoint, log_file=out, env=env)
    spawn = system.spawn

    def role_flags(role: str) -> list[str]:
        if secure is None:
            return []
        from dicontrol.security.profile import config_file

        return ["--zenoh-config", str(config_file(secure, cfg.arm, role).resolve())]

    if secure is not None:
        from dicontrol.security.profile import tls_endpoint

        endpoint = system.endpoint = tls_endpoint(endpoint)
        direct = False
    try:
        if start_router:
            spawn("router", _dic("router", "--listen", endpoint, *role_flags("router")))
            wait_for_tcp(endpoint, timeout_s=15.0, proc=system.procs["router"])
        if after_router is not None:
            after_router(endpoint)
        common = ["--connect", endpoint, "--arm", cfg.arm]
        spawn(
            "orchestrator",
            _dic("orchestrator", *common, *role_flags("orchestrator"), "--config-json", json.dumps(cfg.to_dict())),
        )
        plant_args = ["plant", *common, *role_flags("plant")] + (
            ["--record", str(record)] if record is not None else []
        )
        n = len(cfg.q0)
        agent_args: list[list[str]] = [[*common, *role_flags(f"agent{i}")] for i in range(n)]
        if direct:
            # Zenoh peers relay nothing for other peers, and the router does not relay between
            # peers: the plant and the agents form a full mesh of direct links.
            plant_endpoint, *agent_endpoints = free_tcp_endpoints(n + 1)
            plant_args += ["--peer", "--listen", plant_endpoint]
            for i in range(n):
                agent_args[i] += ["--peer", "--listen", agent_endpoints[i], "--connect", plant_endpoint]
                for j in range(i):
                    agent_args[i] += ["--connect", agent_endpoints[j]]
        sched: list[str] = ["--cpus", ",".join(map(str, cpus))] if cpus else []
        if rt_priority is not None:
            plant_args += ["--rt-priority", str(rt_priority)]
            for args in agent_args:
                args += ["--rt-priority", str(max(1, rt_priority - 1))]
        plant_args += sched
        for args in agent_args:
            args += sched
        spawn("plant", _dic(*plant_args))
        for i in range(n):
            spawn(f"agent{i}", _dic("agent", "--joint", str(i), *agent_args[i]))
        if direct:
            # Started together (each starts in about a second, most of it its imports): a peer that is not
            # listening yet is connected to when it is (Zenoh tries again: RECONNECT), and no agent steps
            # before every peer's token is up (joint_agent/drivers.py wait_for_peers).
            wait_for_tcp(plant_endpoint, timeout_s=30.0, proc=system.procs["plant"], what="the plant")
            for i in range(n):
                wait_for_tcp(agent_endpoints[i], timeout_s=30.0, proc=system.procs[f"agent{i}"], what=f"agent{i}")
    except DicError as exc:  # a part exited or did not listen: its own words are in the log
        system.stop()
        if log_path is not None:
            exc.args = (f"{exc}; see {log_path}", *exc.args[1:])
        raise
    except BaseException:
        system.stop()
        raise
    return system
