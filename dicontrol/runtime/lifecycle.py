"""Process edges: clean shutdown on signals, fetching the resolved configuration."""

from __future__ import annotations

import logging
import os
import signal
import threading
import time
from collections.abc import Callable
from types import FrameType
from typing import Any

from dicontrol.bus.interface import Bus
from dicontrol.common.errors import BusTimeout, ConfigError, WireError
from dicontrol.config.system_config import SystemConfig
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.wire import decode_map, encode_map

log = logging.getLogger("dic")


class Shutdown(BaseException):
    """Raised in the main thread by SIGINT/SIGTERM so every loop unwinds and closes.

    A BaseException, like KeyboardInterrupt: a signal may land inside any
    ``except Exception`` (a decoder turning any msgpack failure into a
    rejection, for one), which must not swallow it.
    """


SUPERVISED_ENV = "DIC_SUPERVISED"  # set by the launcher in every part it starts: the launcher's pid
PR_SET_PDEATHSIG = 1  # prctl(2)


def install_signal_handlers() -> None:
    """SIGTERM (and SIGINT, unless a supervisor started this process) raise Shutdown in the main thread, once.

    Once: a second signal while the process cleans up (a terminal's Ctrl-C and then its supervisor's
    SIGTERM) is logged and ignored, so that the cleanup (the final statistics, closing the session)
    completes instead of being broken off where it stands; a third ends the process at once. A part
    started by ``dic up`` ignores SIGINT (Ctrl-C reaches the whole process group, and ``dic up`` stops
    its parts in order) and gets SIGTERM when its supervisor dies, whatever killed it.
    """
    count = [0]

    def handler(signum: int, frame: FrameType | None) -> None:
        count[0] += 1
        if count[0] == 1:
            raise Shutdown(signal.Signals(signum).name)
        if count[0] == 2:
            log.warning("%s: stopping already (a third signal ends the process at once)", signal.Signals(signum).name)
            return
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)

    signal.signal(signal.SIGTERM, handler)
    supervisor = os.environ.get(SUPERVISED_ENV)
    signal.signal(signal.SIGINT, signal.SIG_IGN if supervisor else handler)
    if supervisor:
        _die_with(supervisor)


def _die_with(supervisor: str) -> None:
    """SIGTERM to this process when the thread that started it exits (Linux); at once if it is gone already."""
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(
            ctypes.c_int(PR_SET_PDEATHSIG),
            ctypes.c_ulong(signal.SIGTERM),
            ctypes.c_ulong(0),
            ctypes.c_ulong(0),
            ctypes.c_ulong(0),
        )
    except (OSError, AttributeError, TypeError):  # no prctl (not Linux): the supervisor stops its parts itself
        return
    if supervisor.isdigit() and os.getppid() != int(supervisor):
        os.kill(os.getpid(), signal.SIGTERM)  # the supervisor died before prctl took effect


def refuse_a_second(bus: Bus, keys: Keys, role: str) -> None:
    """Refuse to start a second ``role`` ("orchestrator" or "plant") on arm ``keys.arm``: ConfigError when that
    role's liveliness token is already up. A second orchestrator would serve other gains beside the first's, a
    second plant other sensing; a part that died has no token (it vanishes within milliseconds), so a restart
    is not refused."""
    if bus.alive(keys.alive(role), timeout_s=0.5):
        raise ConfigError(
            f"{role}: arm {keys.arm!r} already has one ({keys.alive(role)} is alive): an arm has one {role}; "
            f"stop it first, or give this one another --arm"
        )


def fetch_config(bus: Bus, keys: Keys, timeout_s: float, part: str) -> SystemConfig:
    """Ask the orchestrator for the resolved configuration, retrying until ``timeout_s``; ConfigError when more
    than one orchestrator answers (a part joins one arm's orchestrator, never whichever answers first)."""
    deadline = time.monotonic() + timeout_s
    next_note = time.monotonic() + 2.0
    while True:
        replies = bus.query(keys.config, timeout_s=0.5)
        if len(replies) > 1:
            raise ConfigError(
                f"{part}: {len(replies)} orchestrators answer on {keys.config}: an arm has one; stop the others "
                f"(or give each its own --arm) before starting {part}"
            )
        if replies:
            try:
                served = decode_map(replies[0].payload, "config")
            except WireError as exc:
                raise ConfigError(f"{part}: the orchestrator's configuration is invalid: {exc}") from exc
            return check_served_config(served, part)
        now = time.monotonic()
        if now > deadline:
            raise BusTimeout(
                f"{part}: no configuration on {keys.config} for {timeout_s:.0f} s: is `dic orchestrator` "
                f"running with --arm {keys.arm} and connected to the same router?"
            )
        if now > next_note:
            log.info("%s: waiting for the orchestrator on %s", part, keys.config)
            next_note = now + 5.0
        time.sleep(0.1)


def check_served_config(served: dict[str, Any], part: str) -> SystemConfig:
    """The configuration an orchestrator serves, once its protocol version and model hash match this part's.

    Raises ConfigError naming both versions, or both hashes and this host's model file: parts on
    separate hosts must run the same protocol on the same arm.
    """
    from dicontrol.model.arm_file import local_robot
    from dicontrol.model.mujoco_model import model_sha256
    from dicontrol.model.robots import get_robot
    from dicontrol.protocol.wire import PROTOCOL_VERSION

    served = dict(served)
    protocol, theirs = served.pop("protocol", None), served.pop("model_sha256", None)
    copy = served.pop("arm_files", None)
    if protocol != PROTOCOL_VERSION:
        raise ConfigError(
            f"{part}: the orchestrator speaks protocol version {protocol!r}, this {part} version "
            f"{PROTOCOL_VERSION}: run the same version of dic on every host"
        )
    if isinstance(served.get("robot"), str):
        served["robot"] = local_robot(served["robot"], copy, part)
    try:
        cfg = SystemConfig.from_dict(served)
    except ConfigError as exc:
        raise ConfigError(f"{part}: the orchestrator's configuration is invalid: {exc}") from exc
    spec = get_robot(cfg.robot)
    ours = model_sha256(spec)
    if theirs != ours:
        raise ConfigError(
            f"{part}: the orchestrator's model of {cfg.robot} has SHA-256 {theirs!r}, this host's "
            f"{spec.model_path} {ours!r}: every host must have the same model file"
        )
    return cfg


class Watchdog:
    """A daemon thread calling ``check()`` every ``period_s`` while the main thread blocks.

    The main thread waits in Zenoh's blocking ``recv()``, which has no timeout;
    notes ("no sensing for 5 s") and resends are made from here instead.
    """

    def __init__(self, period_s: float, check: Callable[[], None]) -> None:
        self._stop = threading.Event()
        self._period_s = period_s
        self._check = check
        self._thread = threading.Thread(target=self._run, daemon=True, name="dic-watchdog")
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self._period_s):
            try:
                self._check()
            except Exception:  # a watchdog must never die silently mid-run
                log.exception("watchdog check failed")

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)


def setup_logging(part: str, level: str = "INFO") -> None:
    """One log format for every process: time, part, level, message."""
    logging.basicConfig(level=level, format=f"%(asctime)s {part} %(levelname)s %(message)s")


def write_stats(bus: Bus, keys: Keys, part: str, snapshot: dict[str, Any]) -> None:
    """Publish a part's final statistics on ``stats/<part>/final`` (``dic up --stats-json`` collects them)."""
    try:
        pub = bus.publisher(keys.final_stats(part))
        pub.put(encode_map(_plain(snapshot)))
        time.sleep(0.1)  # let it reach subscribers before the session closes
        pub.undeclare()
    except Exception:  # statistics must never turn a clean stop into a crash
        log.exception("%s: could not publish its final statistics", part)


def _plain(obj: Any) -> Any:
    """Statistics as msgpack-able plain data (objects with ``snapshot()`` are replaced by it)."""
    if hasattr(obj, "snapshot"):
        return _plain(obj.snapshot())
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    return obj


def wait_for_tokens(bus: Bus, keys: Keys, parts: list[str], timeout_s: float, who: str, advice: str) -> None:
    """Wait until every part in ``parts`` holds its liveliness token; after ``timeout_s`` go on anyway.

    Says every 5 s what is still missing (with ``advice``), and warns when it gives up.
    """
    want = {keys.alive(p) for p in parts}
    deadline = time.monotonic() + timeout_s
    next_note = time.monotonic() + 5.0
    while missing := sorted(want - bus.alive(keys.alive("*"))):
        now = time.monotonic()
        if now > deadline:
            log.warning("%s: %s not up after %.0f s; starting anyway", who, missing, timeout_s)
            return
        if now > next_note:
            log.info("%s: waiting for %s: %s", who, missing, advice)
            next_note = now + 5.0
        time.sleep(0.05)
