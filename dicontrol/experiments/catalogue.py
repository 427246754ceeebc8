"""Every experiment `dic experiment NAME` runs, by name: the parameters it takes and how it runs them.

The command line parses the flags and prints; what an experiment is given, what it refuses and how it is judged
live here, one entry per experiment, so that a new experiment is one entry and not an edit of the command line.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

from dicontrol.common.errors import ConfigError
from dicontrol.config.system_config import SystemConfig


class Outcome(Protocol):
    """What every experiment returns: whether it passed (a sweep that judges nothing: True) and its summary."""

    @property
    def passed(self) -> bool: ...

    def summary(self) -> str: ...


@dataclass(frozen=True)
class Experiment:
    """One experiment of `dic experiment`.

    Attributes:
        name: As the command line spells it.
        run: (configuration, output folder, parameters by the command line's names, the running arm to attach
            to or None) -> its outcome. Refuses what does not apply with a ConfigError naming it.
        notes: The lines to print after the summary (files written, the verdict's notes), from the outcome.
        mode: The mode the experiment always runs in ("realtime" for realtime-hold), or None: the command's.
            `--pd-loop auto` chooses for it.
    """

    name: str
    run: Callable[[SystemConfig, Path, Mapping[str, Any], Any], Outcome]
    notes: Callable[[Outcome, Path], list[str]] = lambda outcome, out: []
    mode: str | None = None


def _delay_margin(cfg: SystemConfig, out: Path, p: Mapping[str, Any], attach: Any) -> Outcome:
    from dicontrol.experiments.delay_margin import LINKS, run_delay_margins

    if not p["run_s"] > 0:
        raise ConfigError(f"--run-s must be positive, got {p['run_s']:g}")
    links = LINKS if p["link"] == "both" else (p["link"],)
    return run_delay_margins(cfg, out, links, max_delay_s=p["max_delay"], run_s=p["run_s"])


def _margin_notes(outcome: Any, out: Path) -> list[str]:
    return [f"delay-margin: {line}" for line in [*outcome["notes"], *outcome["failures"]]]


def _contact(cfg: SystemConfig, out: Path, p: Mapping[str, Any], attach: Any) -> Outcome:
    from dicontrol.experiments.contact import run_contact

    return run_contact(
        cfg,
        out,
        depth=p["depth"],
        gap=p["gap"],
        margins=not p["no_margin"],
        max_delay_s=p["max_delay"],
        approach_s=p["approach"],
    )


def _splits(cfg: SystemConfig, out: Path, p: Mapping[str, Any], attach: Any) -> Outcome:
    from dicontrol.experiments.splits import run_splits

    if cfg.pd_loop != "agent" or cfg.mode != "lockstep":
        raise ConfigError(
            "dic experiment splits runs both --pd-loop values, in lockstep and in real time itself: "
            "give neither --pd-loop nor --mode"
        )
    if not p["realtime_s"] > 0:
        raise ConfigError(f"--realtime-s must be positive, got {p['realtime_s']:g}")
    return run_splits(cfg, out, realtime_s=p["realtime_s"])


def _realtime_hold(cfg: SystemConfig, out: Path, p: Mapping[str, Any], attach: Any) -> Outcome:
    from dicontrol.experiments.realtime_hold import run_realtime_hold

    if p["in_process"]:
        raise ConfigError("realtime-hold runs in real time: its parts are processes, never in one process")
    return run_realtime_hold(cfg, out, duration_s=p["duration"], pushes=p["pushes"], axis=p["axis"])


def _decoupler_rate(cfg: SystemConfig, out: Path, p: Mapping[str, Any], attach: Any) -> Outcome:
    from dicontrol.experiments.decoupler_rate import run_decoupler_rate

    return run_decoupler_rate(cfg, out, rates_hz=p["rates"], axis=p["axis"])  # a sweep: it judges nothing


def _path(cfg: SystemConfig, out: Path, p: Mapping[str, Any], attach: Any) -> Outcome:
    from dicontrol.experiments.path_following import run_path

    given = {f: v for f, v in (("path_amplitude_m", p["amplitude"]), ("path_period_s", p["period"])) if v is not None}
    return run_path(replace(cfg, **given, path_feedforward=not p["no_feedforward"]), out, shape=p["shape"])


def _large_displacement(cfg: SystemConfig, out: Path, p: Mapping[str, Any], attach: Any) -> Outcome:
    from dicontrol.experiments.large_displacement import run_large_displacement

    return run_large_displacement(cfg, out, axis=p["axis"])


def _beside_unimpaired(run: Callable[..., Any], kwargs: Mapping[str, Any], cfg: SystemConfig, out: Path) -> Any:
    from dicontrol.experiments.impaired import run_beside_unimpaired

    return run_beside_unimpaired(run, cfg, out, **kwargs)


def _step_response(cfg: SystemConfig, out: Path, p: Mapping[str, Any], attach: Any) -> Outcome:
    from dicontrol.experiments.step_response import run_step_response

    if attach is not None:  # a running arm is as it is: no unimpaired run of it to set beside
        return run_step_response(cfg, out, attach=attach, axis=p["axis"])
    return _beside_unimpaired(run_step_response, {"axis": p["axis"]}, cfg, out)


def _static_stiffness(cfg: SystemConfig, out: Path, p: Mapping[str, Any], attach: Any) -> Outcome:
    from dicontrol.experiments.static_stiffness import run_static_stiffness

    if attach is not None:
        return run_static_stiffness(cfg, out, attach=attach, coordinates=p["coordinates"])
    return _beside_unimpaired(run_static_stiffness, {"coordinates": p["coordinates"]}, cfg, out)


EXPERIMENTS: dict[str, Experiment] = {
    e.name: e
    for e in (
        Experiment("static-stiffness", _static_stiffness),
        Experiment("step-response", _step_response),
        Experiment("decoupler-rate", _decoupler_rate),
        Experiment("delay-margin", _delay_margin, _margin_notes),
        Experiment("large-displacement", _large_displacement),
        Experiment("path", _path),
        Experiment(
            "contact",
            _contact,
            lambda outcome, out: [f"contact: wrote {out / 'results.json'}, contact.png and margin_*.png"],
        ),
        Experiment(
            "splits", _splits, lambda outcome, out: [f"splits: wrote {out / 'results.json'}, splits.md and splits.png"]
        ),
        Experiment("realtime-hold", _realtime_hold, mode="realtime"),
    )
}
