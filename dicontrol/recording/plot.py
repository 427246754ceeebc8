"""`dic plot`: the standard figures of an MCAP recording (joint angles, tip and wrench, commands)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from dicontrol.common.errors import DicError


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
                topics=["/joint_states", "/ee_pose", "/log"]
            ):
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
    return {
        "t": np.array(t),
        "q": np.array(q),
        "names": names,
        "tip_t": np.array(tip_t),
        "tip": np.array(tip),
        "wrench_t": np.array(wrench_t),
        "wrench": np.array(wrench),
        "u_t": np.array(u_t),
        "u": np.array(u),
        "logs": logs,
    }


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
    _lines(ax, data["t"], data["q"], data["names"], "joint angle [rad]", f"{path.name}: joint angles")
    written.append(_save(fig, out / f"{path.stem}_joints.png"))

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    tip = (data["tip"] - data["tip"][0]) * 1e3 if len(data["tip"]) else data["tip"]
    _lines(
        top,
        data["tip_t"],
        tip,
        ["x", "y", "z"],
        "tip from its start [mm]",
        f"{path.name}: the tip and the external force",
        xlabel=None,
    )
    _lines(
        bottom,
        data["wrench_t"],
        data["wrench"][:, :3] if len(data["wrench"]) else data["wrench"],
        ["fx", "fy", "fz"],
        "external force [N]",
    )
    written.append(_save(fig, out / f"{path.stem}_tip.png"))

    fig, ax = plt.subplots(figsize=(8, 4))
    _lines(
        ax, data["u_t"], data["u"], data["names"], "actuator command [N m]", f"{path.name}: each joint's newest command"
    )
    written.append(_save(fig, out / f"{path.stem}_commands.png"))
    return written


def _lines(
    ax: Any,
    t: np.ndarray,
    y: np.ndarray,
    labels: list[str],
    ylabel: str,
    title: str | None = None,
    xlabel: str | None = "simulation time [s]",
) -> None:
    """One line per column of y (n_samples, n_lines) against t, labelled; nothing drawn when y is empty."""
    if len(y):
        for i, label in enumerate(labels):
            ax.plot(t, y[:, i], label=label)
        ax.legend(fontsize="small")
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title is not None:
        ax.set_title(title)
    ax.grid(True, alpha=0.3)


def _save(fig: Any, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path
