"""`dic record`: attach to an arm already running and record it until its plant finishes, a duration, or a stop
signal. The command line parses and calls :func:`record_running_arm`."""

from __future__ import annotations

import time
from pathlib import Path

from dicontrol.bus.zenoh_bus import BusOptions
from dicontrol.common.errors import DicError
from dicontrol.launch.client import SystemClient, running_config
from dicontrol.recording.session import recording_path, start_recording, stop_recording
from dicontrol.runtime.lifecycle import Shutdown, install_signal_handlers

POLL_S = 0.1  # how often the plant's final status is looked for [s]


def record_running_arm(opts: BusOptions, arm: str, out: Path, live: int | None, duration_s: float | None) -> bool:
    """Record arm ``arm`` on the bus of ``opts`` into ``out`` (.mcap), also live on port ``live`` if given,
    until its plant reports its end, ``duration_s`` wall seconds pass, or a stop signal; return whether the
    plant's end was seen. Raises DicError for another kind of file, BusTimeout when no arm answers."""
    mcap = recording_path(out)
    if mcap is None:
        raise DicError(f"--out {out}: dic record writes .mcap files")
    install_signal_handlers()
    cfg = running_config(opts, arm, "recorder")
    rec = start_recording(opts, cfg, mcap, live)
    finished = False
    try:
        with SystemClient(opts, cfg.arm, len(cfg.q0)) as client:
            deadline = None if duration_s is None else time.monotonic() + duration_s
            while client.status is None and (deadline is None or time.monotonic() < deadline):
                time.sleep(POLL_S)
            finished = client.status is not None
    except Shutdown:
        pass
    finally:
        stop_recording(rec, {"plant"} if finished else set())  # the plant's final statistics follow its status
    return finished
