"""`dic plot`: the standard figures of an MCAP recording (joint angles, tip and wrench, commands)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from dic_common.errors import DicError


def read_recording(path: Path) -> dict[str, Any]:
    """The series of a recording: t [s], q [rad] and dq [rad/s] per joint, tip [m], wrench [N, N m], u [N m].

    Raises DicError when the file is missing, is not MCAP, or holds no joint states.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    if not path.is_file():
        raise DicError(f"{path}: no such recording")
    t: list[float] = []
    q: list[list[float]] = []
    names: list[str] = []
    tip_t: list[float] = []
    tip: list[list[float]] = []
    wrench_t: list[float] = []
    wrench: list[list[float]] = []
    u_t: list[float] = []
    u: list[list[float]] = []
    logs: list[str] = []
    try:
        with path.open("rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, message, decoded in reader.iter_decoded_messages(
                    topics=["/joint_states", "/ee_pose", "/log"]):
                time_s = message.log_time * 1e-9
                if channel.topic == "/joint_states":
                    t.append(time_s)
                    q.append([j.position for j in decoded.joints])
                    names = [j.name for j in decoded.joints]
                elif channel.topic == "/ee_pose":
                    p = decoded.pose.position
                    tip_t.append(time_s)
                    tip.append([p.x, p.y, p.z])
                else:
                    logs.append(f"{decoded.name}: {decoded.message}")
            f.seek(0)
            for _, channel, message in make_reader(f).iter_messages(topics=["/wrench", "/commands"]):
                data = json.loads(message.data)
                if channel.topic == "/wrench":
                    wrench_t.append(data["t"])
                    wrench.append(data["force"] + data["torque"])
                else:
                    u_t.append(data["t"])
                    u.append(data["u"])
    except (McapError, ValueError, KeyError, EOFError) as exc:
        raise DicError(f"{path} is not a dic recording that can be read ({type(exc).__name__}: {exc})") from None
    if not t:
        raise DicError(f"{path} holds no /joint_states: was the arm running while it was recorded?")
    return {"t": np.array(t), "q": np.array(q), "names": names, "tip_t": np.array(tip_t), "tip": np.array(tip),
            "wrench_t": np.array(wrench_t), "wrench": np.array(wrench), "u_t": np.array(u_t), "u": np.array(u),
            "logs": logs}


def plot_recording(path: Path, out: Path | None = None) -> list[Path]:
    """Write the figures of the recording at ``path`` into ``out`` (default: its folder); return their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = read_recording(path)
    out = path.parent if out is None else out
    out.mkdir(parents=True, exist_ok=True)
    written = []

    fig, ax = plt.subplots(figsize=(8, 4))
    for i, name in enumerate(data["names"]):
        ax.plot(data["t"], data["q"][:, i], label=name)
    ax.set_xlabel("simulation time [s]")
    ax.set_ylabel("joint angle [rad]")
    ax.set_title(f"{path.name}: joint angles")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    written.append(_save(fig, out / f"{path.stem}_joints.png"))

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    if len(data["tip"]):
        start = data["tip"][0]
        for i, axis in enumerate("xyz"):
            top.plot(data["tip_t"], (data["tip"][:, i] - start[i]) * 1e3, label=axis)
    top.set_ylabel("tip from its start [mm]")
    top.legend(fontsize="small")
    top.grid(True, alpha=0.3)
    if len(data["wrench"]):
        for i, axis in enumerate(("fx", "fy", "fz")):
            bottom.plot(data["wrench_t"], data["wrench"][:, i], label=axis)
    bottom.set_xlabel("simulation time [s]")
    bottom.set_ylabel("external force [N]")
    bottom.legend(fontsize="small")
    bottom.grid(True, alpha=0.3)
    top.set_title(f"{path.name}: the tip and the external force")
    written.append(_save(fig, out / f"{path.stem}_tip.png"))

    fig, ax = plt.subplots(figsize=(8, 4))
    if len(data["u"]):
        for i, name in enumerate(data["names"]):
            ax.plot(data["u_t"], data["u"][:, i], label=name)
    ax.set_xlabel("simulation time [s]")
    ax.set_ylabel("actuator command [N m]")
    ax.set_title(f"{path.name}: each joint's newest command")
    ax.legend(fontsize="small")
    ax.grid(True, alpha=0.3)
    written.append(_save(fig, out / f"{path.stem}_commands.png"))
    return written


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
