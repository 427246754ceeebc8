"""An experiment under link impairments, run beside the same experiment without them.

`dic experiment static-stiffness|step-response --impair ...` runs the
unimpaired system first (into OUT/unimpaired), then the impaired one (into
OUT/impaired), and writes OUT/comparison.json with the headline numbers of
both and what the impaired links did.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.harness import progress
from dicontrol.experiments.result import ExperimentResult


def headline(result: Mapping[str, Any]) -> dict[str, Any]:
    """The numbers an experiment is judged by."""
    if result.get("experiment") == "step-response":
        axis = result["axis"]
        return {"rms_error_relative": result["rms_error_relative"][axis], "passed": result["passed"]}
    out = {"passed": result.get("passed")}
    for mode in ("with_decoupler", "without_decoupler"):
        if mode in result:
            out[f"{mode}_error_vs_desired"] = result[mode]["error_vs_desired"]
            out[f"{mode}_error_vs_reference"] = result[mode]["error_vs_reference"]
    return out


def run_beside_unimpaired(
    run: Callable[..., ExperimentResult], cfg: SystemConfig, out_dir: Path, **kwargs: Any
) -> ExperimentResult:
    """``run(cfg, dir, **kwargs)`` without the impairments and with them; return the impaired result,
    with the comparison under ``"beside_unimpaired"`` and in its summary."""
    if not cfg.impairments:
        return run(cfg, out_dir, **kwargs)
    progress(f"first without the {len(cfg.impairments)} impairment rule(s), then with them (seed {cfg.seed})")
    clean = run(replace(cfg, impairments=()), out_dir / "unimpaired", **kwargs)
    impaired = run(cfg, out_dir / "impaired", **kwargs)
    comparison = {
        "impairments": [dict(r) for r in cfg.impairments],
        "seed": cfg.seed,
        "unimpaired": headline(clean),
        "impaired": headline(impaired),
        "impaired_links": impaired.get("part_stats_links", {}),
        "impaired_late_commands": impaired.get("late_commands"),
    }
    (out_dir / "comparison.json").write_text(json.dumps(comparison, indent=2))
    lines = [f"\nbeside the unimpaired run ({out_dir / 'comparison.json'}):"]
    for key in comparison["impaired"]:
        a, b = comparison["unimpaired"][key], comparison["impaired"][key]
        fmt = (lambda v: f"{100 * v:.2f} %") if isinstance(a, float) else str
        lines.append(f"  {key}: unimpaired {fmt(a)}, impaired {fmt(b)}")
    return replace(
        impaired,
        fields={**impaired.fields, "beside_unimpaired": comparison},
        lines=("without the impairments:", *clean.lines, "with them:", *impaired.lines, *lines),
    )
