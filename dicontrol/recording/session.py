"""A recording attached to a running arm's bus: which file ``--record`` names, start it, stop it and log what
it wrote (used by `dic up --record/--live` and `dic record`)."""

from __future__ import annotations

import logging
from pathlib import Path

from dicontrol.bus.zenoh_bus import BusOptions, ZenohBus
from dicontrol.common.errors import DicError
from dicontrol.config.system_config import SystemConfig
from dicontrol.recording.recorder import Recording

log = logging.getLogger("dic")


def recording_path(record: Path | None) -> Path | None:
    """The MCAP file of ``--record`` (None: no recording, or the plant's .npy trace); other kinds refused."""
    if record is None or record.suffix == ".npy":
        return None
    if record.suffix != ".mcap":
        raise DicError(
            f"--record {record}: the kind of recording is chosen by the extension: .mcap (every "
            "channel, for Foxglove and `dic plot`) or .npy (the plant's k, q, dq, tau per step)"
        )
    return record


def start_recording(opts: BusOptions, cfg: SystemConfig, mcap: Path | None, live: int | None) -> Recording:
    """Open a bus session of its own and record arm ``cfg.arm`` into ``mcap`` and/or serve it live on port
    ``live`` (Foxglove's WebSocket)."""
    bus = ZenohBus.open(opts, "recorder")
    try:
        rec = Recording(bus, cfg, mcap, live or 0)
    except BaseException:
        bus.close()
        raise
    if mcap is not None:
        log.info("recording every channel to %s", mcap)
    if live:
        log.info("live view: Foxglove's WebSocket on ws://127.0.0.1:%d (open it in Foxglove or Lichtblick)", live)
    return rec


def stop_recording(rec: Recording, finals: set[str]) -> None:
    """Stop ``rec`` once the parts in ``finals`` sent their final statistics (or its wait ends), close its
    session and log how many messages it wrote."""
    try:
        summary = rec.stop(finals)
    finally:
        rec.recorder.bus.close()
    if rec.path is not None:
        log.info(
            "recorded %s: %s%s%s",
            rec.path,
            summary["messages"],
            f"; rejected {summary['rejected']}" if summary["rejected"] else "",
            f"; {summary['failures']} messages failed (logged)" if summary["failures"] else "",
        )
