"""`dic soak`: the arm in real time for minutes, every part's memory sampled; flat, or not.

The arm is launched (real time by default), a small wrench is put on and taken off every
``WRENCH_PERIOD_S`` so that the arm keeps moving and the orchestrator keeps rescheduling, every
part's statistics are queried at each sample, and every part's resident memory is read from /proc.
A part's memory counts as flat when the Theil-Sen slope over the second half of the run (the
first half holds the start: imports, caches, the allocator settling, the loop statistics' windows
filling) rises by at most ``FLAT_MB`` over a time as long as the whole run: a leak too slow to show
in ten minutes is also too slow to matter in ten minutes. A single jump to a new plateau (buffers
that grew once after a stall) shows in the peak and the second half's rise, reported beside the
slope; the slope ignores it unless it falls near the middle of the second half.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from coupler.task_space import task_to_wrench
from dicontrol.common.errors import DicError
from dicontrol.config.command_defaults import SOAK_MINUTES, SOAK_SAMPLE_S
from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.figures import _pyplot, _save
from dicontrol.experiments.harness import launched, progress
from dicontrol.launch.process_memory import rss_mb
from dicontrol.protocol.part_stats import PlantStats, plain

FLAT_MB = 2.0  # growth allowed, at the second half's rate, over the length of the whole run [MB]
WRENCH_PERIOD_S = 5.0  # the wrench goes on or off this often [s]
WRENCH_N = 2.0  # its force along the first task coordinate [N]


def memory_growth(t_s: np.ndarray, rss_mb: np.ndarray) -> dict[str, float]:
    """One part's memory over a run.

    ``t_s``: sample times [s], shape (N,), N >= 4, increasing; ``rss_mb``: resident memory at those
    times [MB], shape (N,). Returns the first, last and peak [MB]; over the second half of the samples
    their rise (highest less first) [MB] and their Theil-Sen slope [MB/min]; and that slope times the
    whole run's length [MB], the growth the flat check bounds.
    """
    if len(t_s) < 4 or len(t_s) != len(rss_mb):
        raise ValueError(f"need at least 4 samples of time and memory alike, got {len(t_s)} and {len(rss_mb)}")
    from scipy.stats import theilslopes

    th, mh = t_s[len(t_s) // 2 :], rss_mb[len(t_s) // 2 :]
    # Theil-Sen (the median of the slopes between every two samples): a leak rises throughout; one jump to
    # a new plateau away from the middle of the second half leaves most pairs level and the slope near 0.
    slope = float(theilslopes(mh, th / 60.0).slope)
    return {
        "first_mb": float(rss_mb[0]),
        "last_mb": float(rss_mb[-1]),
        "peak_mb": float(rss_mb.max()),
        "second_half_rise_mb": float(mh.max() - mh[0]),
        "slope_mb_per_min": slope,
        "growth_over_run_mb": slope * float(t_s[-1] - t_s[0]) / 60.0,
    }


def run_soak(
    cfg: SystemConfig, out_dir: Path, minutes: float = SOAK_MINUTES, sample_s: float = SOAK_SAMPLE_S
) -> dict[str, Any]:
    """Run ``cfg``'s arm for ``minutes``, sampling every part's memory every ``sample_s`` seconds."""
    if minutes <= 0:
        raise DicError(f"--minutes must be positive, got {minutes:g}")
    if not 0.1 <= sample_s <= minutes * 60 / 4:
        raise DicError(
            f"--sample-s must be between 0.1 s and a quarter of the run ({minutes * 15:g} s), got {sample_s:g}"
        )
    duration = minutes * 60.0
    times: list[float] = []
    rss: dict[str, list[float]] = {}
    steps: list[int] = []
    with launched(cfg, out_dir, f"soak on {cfg.robot}, {cfg.mode}, {minutes:g} min") as h:
        assert h.system is not None
        client, run = h.client, h.run
        w_on = task_to_wrench(run.task, np.eye(len(run.task))[0] * WRENCH_N)
        parts = set(h.system.procs) - {"router"}  # every part but the router answers on stats/<part>
        start = time.monotonic()
        next_sample, next_report, on = start, start + 60.0, False
        next_wrench = start + WRENCH_PERIOD_S
        while (now := time.monotonic()) < start + duration:
            run.check()
            if now >= next_wrench:
                on = not on
                w = w_on if on else np.zeros(6)
                client.set_wrench(w[:3], w[3:])
                next_wrench = now + WRENCH_PERIOD_S  # from now: a slow query must not make toggles pile up
            if now >= next_sample:
                stats = client.all_stats()
                missing = parts - set(stats)
                if missing:
                    raise DicError(f"no statistics from {sorted(missing)} at {now - start:.0f} s of the soak")
                sample = {name: rss_mb(p.pid) for name, p in h.system.procs.items()}
                gone = [name for name, v in sample.items() if v is None]
                if gone:
                    raise DicError(f"parts gone at {now - start:.0f} s of the soak: {gone}")
                times.append(now - start)
                for name, v in sample.items():
                    rss.setdefault(name, []).append(float(v or 0.0))
                steps.append(stats["plant"].k if isinstance(stats["plant"], PlantStats) else 0)
                next_sample = now + sample_s
            if now >= next_report:
                progress(f"  soak: {(now - start) / 60:.0f} of {minutes:g} min, plant at step {steps[-1]:,}")
                next_report += 60.0
            time.sleep(min(0.05, max(0.0, min(next_sample, next_wrench) - time.monotonic())))
        final = client.all_stats()
        missing = parts - set(final)
        if missing:
            raise DicError(f"no final statistics from {sorted(missing)}: the soak's checks need every part's")
    t = np.array(times)
    growth = {name: memory_growth(t, np.array(v)) for name, v in rss.items()}
    plant = final["plant"]
    assert isinstance(plant, PlantStats)  # the statistics of "plant" are decoded as the plant's
    late = list(plant.late_commands)
    # The plant's rate between the first and the last sample [steps/s] (it started before the soak did); in
    # real time its driver catches up on missed ticks, so this follows the wall clock: reported, not checked.
    pace = (steps[-1] - steps[0]) / (times[-1] - times[0]) if len(times) > 1 and times[-1] > times[0] else 0.0
    loop = plant.loop
    checks = {
        # run.check() ended the soak with an error had a part exited; here: each also stopped cleanly
        "every part alive to the end and stopped cleanly": bool(h.exit_codes)
        and all(c == 0 for c in h.exit_codes.values()),
        f"every part's memory flat (at most {FLAT_MB:g} MB over the run at the second half's rate)": all(
            g["growth_over_run_mb"] <= FLAT_MB for g in growth.values()
        ),
        "no safe stop": plant.safe_stop is None,
        "the plant kept stepping": all(b > a for a, b in zip(steps, steps[1:], strict=False)),
    }
    from dicontrol.cluster.code_version import commit

    result = {
        "robot": cfg.robot,
        "commit": commit(),
        "mode": cfg.mode,
        "minutes": minutes,
        "sample_s": sample_s,
        "samples": len(times),
        "steps": steps[-1] if steps else 0,
        "steps_per_s": pace,
        "late_commands": late,
        "command_periods": list(plant.command_periods),
        "pd_loop": cfg.pd_loop,
        "late_fraction": plant.late_share,
        "safe_stop": plain(plant.safe_stop),
        "memory": growth,
        "checks": checks,
        "passed": all(checks.values()),
        "plant_deadline_misses": None if loop is None else loop.deadline_misses,
        "plant_period_us": None if loop is None else plain(loop.period_us),
        "rejected": {part: dict(s.rejected) for part, s in sorted(final.items())},
        "series": {"t_s": times, "rss_mb": rss, "plant_step": steps},
    }
    (out_dir / "soak.json").write_text(json.dumps(result, indent=2, sort_keys=True))
    plot_memory(result, out_dir / "soak.png")
    return result


def plot_memory(result: dict[str, Any], path: Path) -> None:
    """Every part's resident memory against time."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    t = np.array(result["series"]["t_s"]) / 60.0
    for name, values in result["series"]["rss_mb"].items():
        ax.plot(t, values, label=name, lw=1.2)
    ax.axvline(t[len(t) // 2] if len(t) else 0, color="0.6", ls=":", lw=1)  # where the second half starts
    ax.set_xlabel("time [min]")
    ax.set_ylabel("resident memory [MB]")
    ax.set_title(
        f"soak: {result['robot']}, {result['mode']}, {result['minutes']:g} min (flat: the slope after "
        f"the dotted line adds at most {FLAT_MB:g} MB over the run)",
        fontsize=10,
    )
    ax.legend(fontsize=7, ncol=3)
    ax.grid(alpha=0.3)
    _save(plt, fig, path)


def summary(result: dict[str, Any]) -> list[str]:
    refused = sum(n for counts in result["rejected"].values() for n in counts.values())
    lines = [
        f"soak on {result['robot']}, {result['mode']}, {result['minutes']:g} min: {result['steps']:,} steps, "
        f"{result['samples']} samples"
        + (f", late commands {100 * result['late_fraction']:.1f} %" if result["late_fraction"] is not None else "")
        + f", plant deadline misses {result['plant_deadline_misses']}, messages refused {refused:,}"
    ]
    lines.append(
        f"  {'part':<13} {'first':>7} {'last':>7} {'peak':>7} {'2nd-half rise':>14} {'slope':>11} {'over the run':>13}"
    )
    for name, g in result["memory"].items():
        lines.append(
            f"  {name:<13} {g['first_mb']:>7.1f} {g['last_mb']:>7.1f} {g['peak_mb']:>7.1f} "
            f"{g['second_half_rise_mb']:>+14.2f} {g['slope_mb_per_min']:>+7.3f}/min "
            f"{g['growth_over_run_mb']:>+13.2f}"
        )
    lines.append(
        "  (MB; slope: Theil-Sen over the second half of the samples; 'over the run': that slope times "
        "the run's length)"
    )
    for name, ok in result["checks"].items():
        lines.append(f"  {'PASS' if ok else 'FAIL'}  {name}")
    return lines
