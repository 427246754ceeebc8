"""Figures of the experiments (matplotlib, offscreen)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np


def _pyplot() -> Any:
    """matplotlib.pyplot on the offscreen Agg backend (no display here or in CI)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(plt: Any, fig: Any, path: Path) -> None:
    """Lay out, write the PNG and free the figure."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


ANGLES = ("phi", "rx", "ry", "rz")  # task coordinates that are rotations [rad]


def unit_of(coordinate: str, milli: bool = False) -> str:
    """Unit of a task coordinate: m or rad (q<i> joint angles are rad), or mm / mrad."""
    rad = coordinate in ANGLES or coordinate.startswith("q")
    return ("mrad" if rad else "mm") if milli else ("rad" if rad else "m")


def plot_force_displacement(result: dict[str, Any], path: Path) -> None:
    """Force against displacement per task axis, with and without decoupler (paper figs. 4-5)."""
    plt = _pyplot()

    task = result["task"]
    m = len(task)
    K_x = np.array(result["K_desired"])
    K_pd = np.array(result["K_pd_only_prediction"])
    fig, axes = plt.subplots(1, m, figsize=(4.2 * m, 4), squeeze=False)
    unit = {c: ("rad", "N m") for c in ANGLES}
    for i, name in enumerate(task):
        ax = axes[0, i]
        du, fu = unit.get(name, ("m", "N"))
        for decoupler, color, label in ((True, "tab:blue", "with decoupler"), (False, "tab:red", "no decoupler")):
            pts = [
                (s["displacement"][i], s["force"][i])
                for s in result["samples"]
                if s["decoupler"] == decoupler and abs(s["force"][i]) > 0
            ]
            if pts:
                d, f = np.array(pts).T
                ax.scatter(d * 1e3, f, color=color, label=label, zorder=3)
        fmax = max((abs(s["force"][i]) for s in result["samples"]), default=1.0)
        f_line = np.linspace(-fmax, fmax, 2)
        ax.plot(f_line / K_x[i, i] * 1e3, f_line, "k--", lw=1, label=f"desired k={K_x[i, i]:g}")
        pred = [
            (np.linalg.solve(K_pd, s["force"])[i], s["force"][i])
            for s in result["samples"]
            if not s["decoupler"] and abs(s["force"][i]) > 0
        ]
        if pred:
            d, f = np.array(pred).T
            ax.scatter(
                d * 1e3,
                f,
                facecolors="none",
                edgecolors="tab:red",
                s=90,
                label="no decoupler, predicted (J diag(K_theta)^-1 J^T)^-1",
                zorder=2,
            )
        ax.set_xlabel(f"displacement {name} [1e-3 {du}]")
        ax.set_ylabel(f"force {name} [{fu}]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle(f"{result['robot']}: force against displacement (cf. Doyon et al. figs. 4-5)")
    _save(plt, fig, path)


def plot_step_response(
    result: Mapping[str, Any], t: np.ndarray, measured: np.ndarray, theory: np.ndarray, path: Path
) -> None:
    """Measured task coordinates after a step force, with eq. 24 beside them (figs. 6-7)."""
    plt = _pyplot()

    task = result["task"]
    fig, axes = plt.subplots(len(task), 1, figsize=(7, 2.3 * len(task)), sharex=True, squeeze=False)
    for j, name in enumerate(task):
        ax = axes[j, 0]
        unit = unit_of(name, milli=True)
        ax.plot(t, measured[:, j] * 1e3, color="tab:blue", label="measured (distributed system)")
        ax.plot(t, theory[:, j] * 1e3, "k--", lw=1, label="theory, eq. 24")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.grid(alpha=0.3)
        if name == result["axis"]:
            title = f"{name}: RMS difference {100 * result['rms_error_relative'][name]:.2f} % of the steady state"
        else:
            title = f"{name}: RMS difference {1e3 * result['rms_error'][name]:.3f} {unit}"
        ax.set_title(title, fontsize=9)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel("time after the step [s]")
    fig.suptitle(f"{result['robot']}: step force along {result['axis']} (cf. Doyon et al. figs. 6-7)")
    _save(plt, fig, path)


def plot_large_displacement(result: dict[str, Any], path: Path) -> None:
    """Effective stiffness against displacement, without and with eq. 41, beside eq. 39."""
    plt = _pyplot()

    k = result["K_desired"]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for corr, color, label in ((False, "tab:red", "without correction"), (True, "tab:blue", "with eq. 41")):
        rows = [r for r in result["rows"] if r["correction"] == corr]
        d = [abs(r["displacement"][result_axis(result)]) * 1e3 for r in rows]
        ax.plot(d, [r["K_eff"] / k for r in rows], "o-", color=color, label=f"measured, {label}")
        if not corr:
            ax.plot(d, [r["K_eq39"] / k for r in rows], "x", color="k", ms=8, label="eq. 39 on measured dtheta")
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_xlabel(f"displacement along {result['axis']} [1e-3]")
    ax.set_ylabel("K_eff / K_desired")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(f"{result['robot']}: stiffness error of large displacements (section 4)", fontsize=10)
    _save(plt, fig, path)


def result_axis(result: dict[str, Any]) -> int:
    """Index of the experiment's axis in the task coordinates."""
    from dicontrol.model.robots import get_robot

    return get_robot(result["robot"]).task.index(result["axis"])


def plot_path(
    result: dict[str, Any],
    t: np.ndarray,
    desired: np.ndarray,
    measured: np.ndarray,
    err: np.ndarray,
    k_on: np.ndarray,
    k_pd: np.ndarray,
    k_pred: np.ndarray,
    task: tuple[str, ...],
    path: Path,
) -> None:
    """The path in the plane, the tracking error, and the stiffness along x along the path."""
    plt = _pyplot()

    fig, axes = plt.subplots(1, 3, figsize=(14, 4))
    ax = axes[0]
    ax.plot(desired[:, 0] * 1e3, desired[:, 1] * 1e3, "k--", lw=1, label="equilibrium (desired)")
    ax.plot(measured[:, 0] * 1e3, measured[:, 1] * 1e3, color="tab:blue", label="measured, with decoupler")
    ax.set_xlabel(f"{task[0]} [mm]")
    ax.set_ylabel(f"{task[1]} [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    axes[1].plot(t, err * 1e3, color="tab:blue")
    axes[1].set_xlabel("time [s]")
    axes[1].set_ylabel("tracking error [mm]")
    axes[1].grid(alpha=0.3)
    ax = axes[2]
    ax.plot(t, k_on, color="tab:blue", label="with decoupler")
    ax.plot(t, k_pd, color="tab:red", label="without decoupler")
    ax.plot(t, k_pred, "k:", label="PD-only prediction")
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("time [s]")
    ax.set_ylabel(f"K_eff,{task[0]} / K_{task[0]}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(
        f"{result['robot']}: equilibrium along a {result['shape']}, rescheduled at {result['schedule_rate_hz']:g} Hz"
    )
    _save(plt, fig, path)


def plot_decoupler_rate(result: dict[str, Any], path: Path) -> None:
    """RMS difference from eq. 24 against the decoupler rate, held and extrapolated peer angles."""
    plt = _pyplot()

    axis = result["axis"]
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for hold, color, label in (
        ("zero", "tab:red", "peer data held (paper)"),
        ("first", "tab:blue", "angles extrapolated with velocity"),
        ("second", "tab:green", "angles and velocities extrapolated with acceleration"),
    ):
        rows = [r for r in result["rows"] if r["peer_hold"] == hold]
        if not rows:
            continue
        ax.plot(
            [r["decoupler_rate_hz"] for r in rows],
            [100 * r["rms_error_relative"][axis] for r in rows],
            "o-",
            color=color,
            label=label,
        )
    ax.axhline(100 * result["tolerance"], color="k", ls="--", lw=0.8, label="bound")
    ax.axvline(100, color="gray", ls=":", lw=0.8)
    ax.set_xscale("log")
    ax.set_xlabel("decoupler rate [Hz] (paper: 100 Hz)")
    ax.set_ylabel(f"RMS(measured - eq. 24) along {axis} [% of steady state]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(f"{result['robot']}: how slow may the decoupler be?", fontsize=10)
    _save(plt, fig, path)


def plot_delay_margin(result: dict[str, Any], path: Path) -> None:
    """Growth rate of the slowest mode against the link delay: measured runs and the linear theory."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    curve = result["curve"]
    d = np.array([c["delay_s"] for c in curve]) * 1e3
    pred = np.array([np.nan if c["predicted_growth_per_s"] is None else c["predicted_growth_per_s"] for c in curve])
    meas = np.array([min(c["measured_growth_per_s"], 50.0) for c in curve])
    ax.plot(d, pred, "-", color="C0", label="predicted (linearized, spectral radius)")
    ax.plot(d, meas, "o", color="C3", label="measured (in-process lockstep run; diverged runs capped at 50)")
    ax.axhline(0.0, color="0.5", lw=0.8)
    for key, style, name in (
        ("predicted_margin_s", "--", "predicted onset"),
        ("measured_margin_s", ":", "measured onset"),
    ):
        if result[key] is not None:
            ax.axvline(result[key] * 1e3, ls=style, color="k", lw=1, label=f"{name} {result[key] * 1e3:g} ms")
    ax.set_xlabel(f"delay on every {result['link']} link [ms]")
    ax.set_ylabel("growth rate [1/s] (> 0: unstable)")
    ax.set_title(
        f"{result['robot']}: delay margin of the {result['link']} links "
        f"(decoupler {result['decoupler_rate_hz']:g} Hz, hold {result['peer_hold']})"
    )
    ax.legend(fontsize=8)
    _save(plt, fig, path)


def plot_stability_map(result: dict[str, Any], path: Path) -> None:
    """Predicted growth rate over delay and decoupler rate (theory): where the loop is stable."""
    plt = _pyplot()
    m = result["map"]
    growth = np.array(m["growth_per_s"])
    fig, ax = plt.subplots(figsize=(7, 4.2))
    d = np.array(m["delays_s"]) * 1e3
    rates = np.array(m["rates_hz"])
    mesh = ax.pcolormesh(
        d, np.arange(len(rates)), np.clip(growth, -5, 5), cmap="coolwarm", vmin=-5, vmax=5, shading="nearest"
    )
    if len(rates) > 1:
        ax.contour(d, np.arange(len(rates)), growth, levels=[0.0], colors="k")
    if result["measured_margin_s"] is not None and result["decoupler_rate_hz"] in list(rates):
        ax.plot(
            result["measured_margin_s"] * 1e3,
            list(rates).index(result["decoupler_rate_hz"]),
            "k*",
            ms=12,
            label="measured onset",
        )
        ax.legend(fontsize=8, loc="upper right")
    ax.set_yticks(np.arange(len(rates)), [f"{r:g}" for r in rates])
    ax.set_xlabel(f"delay on every {result['link']} link [ms]")
    ax.set_ylabel("decoupler rate [Hz]")
    ax.set_title(f"{result['robot']}: predicted growth rate (black: 0, the margin; red: unstable)")
    fig.colorbar(mesh, ax=ax, label="growth rate [1/s], clipped at +-5")
    _save(plt, fig, path)


def plot_contact(result: dict[str, Any], phases: dict[str, dict[str, np.ndarray]], path: Path) -> None:
    """The normal force against time after each change (decoupler on, then off): the plant's ground truth,
    the torque sensors' estimate, the theory's steady force; and the tip's penetration."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 6), sharex="col", gridspec_kw={"height_ratios": [2, 1]})
    titles = {"decoupler": "with the decoupler", "pd_only": "PD loops alone"}
    for col, (name, ph) in enumerate(phases.items()):
        ax, ax2 = axes[0][col], axes[1][col]
        r = result[name]
        ax.plot(ph["t"], ph["force"], color="C0", lw=1.2, label="measured (plant/contact)")
        if len(ph["estimate"]):
            ax.plot(
                ph["t_estimate"],
                ph["estimate"],
                ".",
                color="C1",
                ms=2.5,
                label="estimated (torque sensors, J^-T tau_ext)",
            )
        ax.axhline(
            r["force_predicted_n"],
            ls="--",
            color="k",
            lw=1,
            label=f"theory {r['force_predicted_n']:.3g} N (measured {r['force_measured_n']:.3g} N)",
        )
        ax.set_ylabel("normal force [N]")
        ax.set_title(f"{result['robot']}: {titles[name]}")
        ax.legend(fontsize=7, loc="lower right")
        ax2.plot(ph["t"], np.asarray(ph["penetration"]) * 1e3, color="C2", lw=1)
        ax2.axhline(0.0, color="0.5", lw=0.8)
        ax2.set_ylabel("tip penetration [mm]")
        ax2.set_xlabel("time after the change [s]")
    fig.suptitle(f"{result['surface']}: equilibrium {result['depth_m'] * 1e3:g} mm behind the surface", fontsize=9)
    _save(plt, fig, path)
