"""A study's table (results.csv) and page (study.md) with its figures: each metric against each axis (lines
for one axis, a heatmap for each pair), the seeds as spread, the model's prediction beside the measurement."""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dicontrol.studies.point_run import METRICS, PREDICTED, PointResult
from dicontrol.studies.study_file import Study, StudyPoint
from dicontrol.studies.verify import Verification

UNITS = {
    "rms_error": "fraction of the steady state",
    "stiffness_error": "fraction of ‖K_x‖",
    "margin_measured_s": "s",
    "margin_predicted_s": "s",
}


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # the shortest text that reads back as the same number: the table is bit for bit
    if isinstance(value, list):
        return " + ".join(map(str, value))
    return str(value)


def columns(study: Study) -> list[str]:
    return [
        "point",
        *study.axis_names,
        "seed",
        "experiment",
        "passed",
        "stable",
        *METRICS[study.experiment],
        *(f"{m}_predicted" for m in PREDICTED[study.experiment]),
        "stable_predicted",
        "growth_predicted_per_s",
        "nominal_prediction",
        "error",
        "commit",
        "wall_s",
        "worker",
        "key",
    ]


def row(study: Study, point: StudyPoint, result: PointResult | None) -> list[str]:
    axes = [_cell(v) for _, v in point.axes]
    if result is None:
        return [
            str(point.index),
            *axes,
            str(point.seed),
            study.experiment,
            *[""] * (len(columns(study)) - 5 - len(axes) - 1),
            point.key,
        ]
    metrics = [_cell(result.metrics.get(m)) for m in METRICS[study.experiment]]
    predicted = [_cell(result.predicted.get(m)) for m in PREDICTED[study.experiment]]
    return [
        str(point.index),
        *axes,
        str(point.seed),
        study.experiment,
        _cell(result.passed),
        _cell(result.stable),
        *metrics,
        *predicted,
        _cell(result.stable_predicted),
        _cell(result.growth_predicted_per_s),
        _cell(result.nominal_prediction),
        result.error or "",
        result.commit,
        f"{result.wall_s:.2f}",
        result.worker,
        point.key,
    ]


def write_table(study: Study, results: Sequence[PointResult | None], path: Path) -> Path:
    """results.csv: one row per point, in the study's order (a point not run yet has only its axes)."""
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns(study))
        for point, result in zip(study.points, results, strict=True):
            w.writerow(row(study, point, result))
    return path


def _value(result: PointResult | None, metric: str, predicted: bool = False) -> float:
    """A point's measured ``metric`` (or the model's prediction of it), NaN where there is none."""
    values = None if result is None else result.predicted if predicted else result.metrics
    value = None if values is None else values.get(metric)
    return math.nan if value is None else float(value)


def _groups(
    study: Study, results: Sequence[PointResult | None], on: tuple[int, ...]
) -> dict[tuple[int, ...], list[tuple[StudyPoint, PointResult | None]]]:
    """Points grouped by the value indices of the axes ``on`` (the other axes and the seeds pooled)."""
    index = {name: {str(v): i for i, v in enumerate(values)} for name, values in study.axes}
    groups: dict[tuple[int, ...], list[tuple[StudyPoint, PointResult | None]]] = {}
    for point, result in zip(study.points, results, strict=True):
        where = tuple(index[study.axes[a][0]][str(point.axes[a][1])] for a in on)
        groups.setdefault(where, []).append((point, result))
    return groups


def _label(value: Any) -> str:
    """An axis value as a tick label: one line per impairment rule and per field."""
    items = value if isinstance(value, list) else [value]
    return "\n".join(str(v).replace(",", ",\n") for v in items)


def plot_lines(study: Study, results: Sequence[PointResult | None], metric: str, axis: int, path: Path) -> Path:
    """``metric`` against one axis: the median over every other axis and seed, their range as a band, each point
    as a dot (× where it was measured unstable); the axis values the model predicts unstable shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    name, values = study.axes[axis]
    others = tuple(i for i in range(len(study.axes)) if i != axis)
    combos = list(itertools.product(*(range(len(study.axes[i][1])) for i in others)))
    per_line = len(combos) <= 6  # one line per combination of the other axes; beyond that, pooled
    lines = combos if per_line else [None]
    groups = _groups(study, results, (axis, *others))
    fig, ax = plt.subplots(figsize=(max(5.5, 1.5 + 0.9 * len(values)), 4.0))
    xs = np.arange(len(values))
    for n, combo in enumerate(lines):
        med, lo, hi, model = [], [], [], []
        for i in range(len(values)):
            members = [
                m for where, ms in groups.items() if where[0] == i and (combo is None or where[1:] == combo) for m in ms
            ]
            p = np.array([_value(r, metric, predicted=True) for _, r in members])
            model.append(np.median(p[np.isfinite(p)]) if np.isfinite(p).any() else np.nan)
            v = np.array([_value(r, metric) for _, r in members])
            v = v[np.isfinite(v)]
            med.append(np.median(v) if len(v) else np.nan)
            lo.append(v.min() if len(v) else np.nan)
            hi.append(v.max() if len(v) else np.nan)
            for _, r in members:
                y = _value(r, metric)
                if np.isfinite(y) and r is not None:
                    if r.stable is False:
                        ax.plot(i, y, "x", color="k", ms=7, mew=1.5)
                    if r.stable_predicted is False:
                        ax.plot(i, y, "o", mfc="none", mec="C3", ms=9)
        label = (
            "median"
            if combo is None
            else ", ".join(
                f"{study.axes[o][0]}={_label(study.axes[o][1][c])}".replace("\n", " ")
                for o, c in zip(others, combo, strict=True)
            )
            or "median"
        )
        ax.fill_between(xs, lo, hi, color=f"C{n}", alpha=0.15)
        ax.plot(xs, med, "-o", color=f"C{n}", ms=3, label=label)
        if np.isfinite(model).any():
            ax.plot(xs, model, "--", color=f"C{n}", lw=1, label=f"{label}: linear model" if per_line else "model")
    ax.set_xticks(xs, [_label(v) for v in values], fontsize=7)
    ax.set_xlabel(name)
    ax.set_ylabel(f"{metric} ({UNITS.get(metric, '')})")
    ax.set_title(
        f"{study.experiment} on {Path(study.robot).stem}: {metric} against {name}; band: the seeds' "
        "range; dashed: the linear model\nred circle: predicted unstable by the linear model; "
        "×: measured unstable",
        fontsize=8,
    )
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_heatmap(
    study: Study, results: Sequence[PointResult | None], metric: str, axes: tuple[int, int], path: Path
) -> Path:
    """``metric`` over a pair of axes: the median over the others and the seeds per cell, the predicted
    stability boundary drawn between cells the model calls stable and unstable, × on cells measured unstable."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (na, va), (nb, vb) = study.axes[axes[0]], study.axes[axes[1]]
    groups = _groups(study, results, axes)
    grid = np.full((len(vb), len(va)), np.nan)
    predicted_unstable = np.zeros((len(vb), len(va)), dtype=bool)
    measured_unstable = np.zeros_like(predicted_unstable)
    for (i, j), members in groups.items():
        v = np.array([_value(r, metric) for _, r in members])
        v = v[np.isfinite(v)]
        grid[j, i] = np.median(v) if len(v) else np.nan
        done = [r for _, r in members if r is not None]
        predicted_unstable[j, i] = bool(done) and all(r.stable_predicted is False for r in done)
        measured_unstable[j, i] = any(r.stable is False for r in done)
    fig, ax = plt.subplots(figsize=(max(5.5, 1.5 + 1.0 * len(va)), max(3.4, 1.4 + 0.6 * len(vb))))
    image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis")
    fig.colorbar(image, ax=ax, label=f"{metric} ({UNITS.get(metric, '')})")
    for j, i in itertools.product(range(len(vb)), range(len(va))):
        if np.isfinite(grid[j, i]):
            ax.text(i, j, f"{grid[j, i]:.3g}", ha="center", va="center", fontsize=6, color="w")
        if measured_unstable[j, i]:
            ax.plot(i, j, "x", color="C3", ms=12, mew=2)
        # The predicted boundary: an edge between a cell predicted stable and one predicted unstable.
        if i + 1 < len(va) and predicted_unstable[j, i] != predicted_unstable[j, i + 1]:
            ax.plot([i + 0.5, i + 0.5], [j - 0.5, j + 0.5], color="C3", lw=2.5)
        if j + 1 < len(vb) and predicted_unstable[j, i] != predicted_unstable[j + 1, i]:
            ax.plot([i - 0.5, i + 0.5], [j + 0.5, j + 0.5], color="C3", lw=2.5)
    ax.set_xticks(range(len(va)), [_label(v) for v in va], fontsize=7)
    ax.set_yticks(range(len(vb)), [_label(v) for v in vb], fontsize=7)
    ax.set_xlabel(na)
    ax.set_ylabel(nb)
    ax.set_title(
        f"{metric}, median per cell\nred line: the linear model's stability boundary; ×: measured unstable", fontsize=8
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _file_name(*parts: str) -> str:
    """A figure's file name from its metric and axes, with only letters, digits, ``-`` and ``_``."""
    return "-".join("".join(c if c.isalnum() or c in "-_" else "_" for c in part) for part in parts) + ".png"


def write_page(
    study: Study, results: Sequence[PointResult | None], out: Path, verification: Verification | None = None
) -> Path:
    """study.md and its figures in ``out``: counts, agreement of measured and predicted stability, the figures."""
    done = [r for r in results if r is not None]
    commits = sorted({r.commit for r in done if r.commit})
    lines = [
        f"# Study: {study.experiment} on {Path(study.robot).stem}",
        "",
        f"From `{study.path}`: {len(study.points)} points, the product of "
        + " × ".join(f"{name} ({len(values)})" for name, values in study.axes)
        + f" × seeds ({len(study.seeds)}); {len(done)} finished"
        + (f", on commit {', '.join(commits)}" if commits else "")
        + ". The table is "
        "[results.csv](results.csv), one row per point.",
        "",
    ]
    realtime = sum(p.realtime for p in study.points)
    if realtime:
        lines += [
            f"{realtime} of the points ran in real time: each over real processes, one at a time after the "
            "lockstep ones, on every core the study's process may use (run.json: `realtime_points`).",
            "",
        ]
    judged = [r for r in done if r.stable is not None and r.stable_predicted is not None]
    if judged:
        agree = sum(r.stable == r.stable_predicted for r in judged)
        nominal = [r for r in judged if r.nominal_prediction]
        agree_nominal = sum(r.stable == r.stable_predicted for r in nominal)
        measured = (
            "stayed bounded over its record (a slowly growing mode does not show in a step response's "
            "2.5 s; the delay-margin experiment measures stability)"
            if study.experiment == "step-response"
            else "was stable"
        )
        lines += [
            f"Whether a point {measured} and the linear model's verdict agree on {agree} of {len(judged)} "
            "points"
            + (
                f" ({agree_nominal} of {len(nominal)} with fixed delays only; the model leaves out jitter, "
                "loss, duplicates and reordering)"
                if len(nominal) != len(judged)
                else ""
            )
            + ".",
            "",
        ]
    for metric in PREDICTED[study.experiment]:
        pairs = [
            (_value(r, metric), _value(r, metric, predicted=True)) for r in done if r.stable and r.nominal_prediction
        ]
        pairs = [(m, p) for m, p in pairs if np.isfinite(m) and np.isfinite(p) and m != 0]
        if pairs:
            rel = np.array([abs(p - m) / abs(m) for m, p in pairs])
            lines += [
                f"On the {len(pairs)} points with fixed delays only that stayed bounded, the linear model's "
                f"{metric} is within {100 * np.median(rel):.1f} % of the measured one at the median and "
                f"{100 * rel.max():.1f} % at most; {int(np.sum(rel <= 0.1))} of them within 10 %.",
                "",
            ]
    failed = [r for r in done if r.error is not None]
    if failed:
        lines += [f"{len(failed)} points did not finish; their errors are in the table's `error` column.", ""]
    if verification is not None and verification.checks:
        same = sum(c.equal for c in verification.checks)
        lines += [
            f"Of {len(verification.checks)} points drawn at random and run again over real processes "
            f"([verification.json](verification.json)), {same} gave the same metrics bit for bit"
            + (
                "."
                if same == len(verification.checks)
                else ": " + "; ".join(c.label for c in verification.checks if not c.equal) + " did not."
            ),
            "",
        ]
    figures = out / "figures"
    figures.mkdir(exist_ok=True)
    metrics = [m for m in METRICS[study.experiment] if any(np.isfinite(_value(r, m)) for r in done)]
    for metric in metrics:
        lines += [f"## {metric}", ""]
        for a, (name, values) in enumerate(study.axes):
            if len(values) < 2:
                continue
            png = plot_lines(study, results, metric, a, figures / _file_name(metric, name))
            lines += [f"![{metric} against {name}](figures/{png.name})", ""]
        for a, b in itertools.combinations(range(len(study.axes)), 2):
            if len(study.axes[a][1]) < 2 or len(study.axes[b][1]) < 2:
                continue
            png = plot_heatmap(
                study, results, metric, (a, b), figures / _file_name(metric, study.axes[a][0], study.axes[b][0])
            )
            lines += [f"![{metric} over {study.axes[a][0]} and {study.axes[b][0]}](figures/{png.name})", ""]
    page = out / "study.md"
    page.write_text("\n".join(lines))
    return page
