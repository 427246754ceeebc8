"""`dic experiment decoupler-rate`: how slow may the decoupler be? Step response against eq. 24 per rate.

The mission's question in one figure: the same step as `step-response`, on
the distributed system, for decoupler rates from well below the paper's
100 Hz up to the control rate, with the peers' angles held (the paper) and
extrapolated with their velocity.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from dicontrol.config.command_defaults import DECOUPLER_RATES_HZ
from dicontrol.config.system_config import PEER_HOLDS, SystemConfig
from dicontrol.experiments.harness import progress
from dicontrol.experiments.result import ExperimentResult
from dicontrol.experiments.step_response import TOL_RMS, run_step_response

HOLD_LABEL = {"zero": "held", "first": "first-order", "second": "second-order"}


def run_decoupler_rate(
    cfg: SystemConfig,
    out_dir: Path,
    rates_hz: tuple[float, ...] = DECOUPLER_RATES_HZ,
    axis: str = "x",
    holds: tuple[str, ...] = PEER_HOLDS,
) -> ExperimentResult:
    """Step responses for every rate and peer hold; write results.json and decoupler_rate.png."""
    rows = []
    total = len(holds) * len(rates_hz)
    for n, (rate, hold) in enumerate(((r, h) for r in rates_hz for h in holds), start=1):
        progress(f"decoupler-rate [{n}/{total}]: {rate:g} Hz, peer data {HOLD_LABEL[hold]}")
        run_cfg = replace(cfg, decoupler_rate_hz=rate, schedule_rate_hz=min(cfg.schedule_rate_hz, rate), peer_hold=hold)
        sub = out_dir / f"{rate:g}hz-{hold}"
        r = run_step_response(run_cfg, sub, axis=axis)
        rows.append(
            {
                "decoupler_rate_hz": rate,
                "peer_hold": hold,
                "rms_error_relative": r["rms_error_relative"],
                "passed": r["passed"],
            }
        )
    result = {
        "experiment": "decoupler-rate",
        "robot": cfg.robot,
        "axis": axis,
        "tolerance": TOL_RMS,
        "rows": rows,
        "holds": list(holds),
        "config": cfg.to_dict(),
    }
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "results.json").write_text(json.dumps(result, indent=2))
    from dicontrol.experiments.figures import plot_decoupler_rate

    plot_decoupler_rate(result, out_dir / "decoupler_rate.png")
    lines = [
        f"\ndecoupler rate against the step response of eq. 24, {cfg.robot}, step along {axis}",
        f"  {'rate':>8s} "
        + " ".join(f"{HOLD_LABEL[h]:>13s}" for h in holds)
        + f"   (RMS along {axis}, this project's target {100 * TOL_RMS:.0f} %)",
    ]
    for rate in rates_hz:
        cells = [next(x for x in rows if x["decoupler_rate_hz"] == rate and x["peer_hold"] == h) for h in holds]
        lines.append(f"  {rate:6g} Hz " + " ".join(f"{100 * c['rms_error_relative'][axis]:11.2f} %" for c in cells))
    return ExperimentResult("decoupler-rate", result, True, tuple(lines))  # a sweep has no pass/fail: it reports
