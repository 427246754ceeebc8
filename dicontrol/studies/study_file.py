"""A study file: one experiment on one arm over the product of its axes and seeds, every point checked first.

```yaml
experiment: step-response     # step-response, static-stiffness, delay-margin, contact, realtime-hold
robot: planar3r               # a catalogue name or an imported arm's FILE.yaml (from the study file's folder)
options: {pd-loop: drive}     # any option of `dic experiment EXPERIMENT`, spelled as in options files
axes:                         # the study is the product of the axes, in this order
  impair: ["angle:delay=0ms", "angle:delay=10ms,jitter=5ms", ["angle:delay=20ms", "cmd:loss=1%"]]
  pd-loop: [agent, drive]
  angle:jitter: [0ms, 5ms]    # LINK[:SELECTOR]:FIELD: one impairment field, added after the impair rules
seeds: [1, 2, 3]              # default [0]
```

A point's options are ``options`` with its axis values over them; they are read by the same parser as the
flags of `dic experiment`, and the point's configuration is built and checked as that command builds it,
so a point runs exactly what `dic experiment EXPERIMENT` with those flags would.
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import itertools
import json
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from dicontrol.common.bounded_yaml import load_yaml
from dicontrol.common.errors import ConfigError, DicError, quoted
from dicontrol.config.impairments import FIELDS, LINKS
from dicontrol.config.system_config import SystemConfig
from dicontrol.options.command_parser import CommandParser

EXPERIMENTS = ("step-response", "static-stiffness", "delay-margin", "contact", "realtime-hold")
# Options a point cannot take: the study sets them (robot, seed), or they name a place to run or write.
NOT_IN_A_POINT = ("robot", "seed", "out", "connect", "zenoh-config", "arm", "in-process")
KEYS = ("experiment", "robot", "options", "axes", "seeds")
MAX_POINTS = 100_000
# An axis over one field of one link's impairment (``angle:delay``, ``cmd:1:loss``): each value adds the rule
# ``LINK[:SELECTOR]:FIELD=VALUE`` after the point's own impair rules (rules apply in order).
FIELD_AXIS = re.compile(rf"^(?:{'|'.join(LINKS)})(?::[^:=,]+)?:(?:{'|'.join(FIELDS)})$")


class StudyError(DicError, ValueError):
    """A study file that cannot run: the message names the file, the point where there is one, and the reason."""


@dataclass(frozen=True)
class StudyPoint:
    """One point of a study.

    Attributes:
        index: Its place in the study's order (the axes' product, seeds innermost), from 0.
        axes: (axis name, value as the file wrote it) for each axis, in the file's order.
        seed: The impairments' seed.
        argv: The options of `dic experiment EXPERIMENT` that set it up (``--robot R --impair=...``).
        key: sha256 of everything that decides its result: the configuration, the experiment's own
            parameters, the arm's model and the code's version (code_version).
    """

    index: int
    axes: tuple[tuple[str, Any], ...]
    seed: int
    argv: tuple[str, ...]
    key: str
    realtime: bool = False  # a real-time point: real processes on cores of their own, one point at a time

    def label(self) -> str:
        """``impair=angle:delay=10ms pd-loop=drive seed=1``."""
        return " ".join([*(f"{name}={_shown(value)}" for name, value in self.axes), f"seed={self.seed}"])


@dataclass(frozen=True)
class Study:
    """A study file, read and every point checked (``load_study``)."""

    path: Path
    experiment: str
    robot: str
    options: dict[str, Any]
    axes: tuple[tuple[str, tuple[Any, ...]], ...]
    seeds: tuple[int, ...]
    points: tuple[StudyPoint, ...]

    @property
    def axis_names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.axes)


def _shown(value: Any) -> str:
    return "+".join(map(str, value)) if isinstance(value, list) else str(value)


@functools.cache
def experiment_parser(experiment: str) -> CommandParser:
    """The parser of `dic experiment EXPERIMENT` (built once per process)."""
    from dicontrol.options.experiment_options import experiment_parser as build

    return build(experiment)


def point_config(args: argparse.Namespace) -> SystemConfig:
    """A point's configuration from its parsed words, as `dic experiment` builds it (lockstep: in process)."""
    from dicontrol.options.system_options import config_from_args

    return config_from_args(args)


def experiment_params(experiment: str, args: argparse.Namespace) -> dict[str, Any]:
    """The experiment's own parameters of a point (what is not in its configuration), JSON-ready."""
    if experiment == "step-response":
        return {"axis": args.axis}
    if experiment == "static-stiffness":
        return {"coordinates": list(args.coordinates) if args.coordinates else None}
    if experiment == "contact":
        return {
            "depth_m": args.depth,
            "gap_m": args.gap,
            "approach_s": args.approach,
            "margins": not args.no_margin,
            "max_delay_s": args.max_delay,
        }
    if experiment == "realtime-hold":
        return {"duration_s": args.duration, "pushes": args.pushes, "axis": args.axis}
    return {"link": args.link, "max_delay_s": args.max_delay}


def check_point(experiment: str, args: argparse.Namespace, cfg: SystemConfig) -> None:
    """What `dic experiment` would refuse before it runs, and what a study point cannot do; ConfigError says why."""
    from dicontrol.experiments.delay_margin import check_delay_margin
    from dicontrol.experiments.step_response import step_axis

    if cfg.redundancy != "augmented" and experiment != "static-stiffness":
        raise ConfigError(f"redundancy {cfg.redundancy} applies to static-stiffness only")
    if experiment == "step-response":
        step_axis(cfg, args.axis)
    if experiment == "realtime-hold":
        from dicontrol.experiments.realtime_hold import check_hold

        check_hold(cfg, args.duration, args.pushes, args.axis)
    if experiment == "delay-margin":
        if args.link not in ("angle", "local"):
            raise ConfigError(f"a delay-margin point measures one link class: link angle or local, not {args.link}")
        check_delay_margin(cfg, args.link)


def point_key(experiment: str, cfg: SystemConfig, params: dict[str, Any]) -> str:
    """sha256 of what decides a point's result (see StudyPoint.key)."""
    from dicontrol.cluster.code_version import code_version
    from dicontrol.model.mujoco_model import model_sha256
    from dicontrol.model.robots import get_robot

    config = cfg.to_dict()
    config.pop("arm", None)  # a name on the bus, nothing the physics sees
    text = json.dumps(
        {
            "experiment": experiment,
            "config": config,
            "params": params,
            "model": model_sha256(get_robot(cfg.robot)),
            "code": code_version(),
        },
        sort_keys=True,
        default=str,
    )
    return hashlib.sha256(text.encode()).hexdigest()


def parse_point(experiment: str, argv: tuple[str, ...]) -> tuple[argparse.Namespace, SystemConfig]:
    """A point's options parsed and its configuration built (DicError or ConfigError saying why not)."""
    try:
        args = experiment_parser(experiment).parse_args(list(argv))
    except SystemExit:  # argparse has printed its reason
        raise DicError(f"the options {' '.join(argv)} do not parse (see the message above)") from None
    cfg = point_config(args)
    return args, replace(cfg, mode="realtime") if experiment == "realtime-hold" else cfg


def _point_options(options: dict[str, Any], chosen: dict[str, Any]) -> dict[str, Any]:
    """A point's options: the study's, its axis values over them, its field axes' rules after its impair rules."""
    merged = {**options, **{k: v for k, v in chosen.items() if not FIELD_AXIS.match(k)}}
    rules = [f"{k}={v}" for k, v in chosen.items() if FIELD_AXIS.match(k)]
    if rules:
        given = merged.get("impair") or []
        merged["impair"] = [*(given if isinstance(given, list) else [given]), *rules]
    return merged


def load_study(path: Path) -> Study:
    """Read and check a study file: every point is parsed, configured and checked before anything runs.

    Raises StudyError naming the file, the key or the point, and the reason.
    """
    import yaml

    from dicontrol.options.options_file import mapping_arguments

    try:
        data = load_yaml(path.read_text())
    except OSError as exc:
        raise StudyError(f"cannot read the study file {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise StudyError(f"{path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise StudyError(f"{path} must hold a map with {', '.join(KEYS)}")
    unknown = sorted(set(map(str, data)) - set(KEYS))
    if unknown:
        raise StudyError(f"{path}: unknown key {quoted(unknown[0])}; valid: {', '.join(KEYS)}")
    experiment = data.get("experiment")
    if experiment not in EXPERIMENTS:
        raise StudyError(
            f"{path}: experiment {quoted(experiment)} cannot run in a study here; valid: {', '.join(EXPERIMENTS)}"
        )
    robot = data.get("robot")
    if not isinstance(robot, str) or not robot:
        raise StudyError(f"{path}: robot must name a catalogue arm or an arm's FILE.yaml, got {quoted(robot)}")
    if robot.endswith((".yaml", ".yml")) and not Path(robot).is_absolute():
        robot = str((path.parent / robot).resolve())
    options = data.get("options") or {}
    axes_in = data.get("axes") or {}
    if not isinstance(options, dict) or not isinstance(axes_in, dict):
        raise StudyError(f"{path}: options and axes must be maps of option: value (axes: option: [values])")
    seeds_in = data.get("seeds", [0])
    if (
        not isinstance(seeds_in, list)
        or not seeds_in
        or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds_in)
    ):
        raise StudyError(f"{path}: seeds must be a non-empty list of integers >= 0, got {quoted(seeds_in)}")
    if len(set(seeds_in)) != len(seeds_in):
        raise StudyError(f"{path}: seeds repeat: {seeds_in}")
    command = experiment_parser(experiment)
    where = str(path)
    for name in [*options, *axes_in]:
        if str(name).replace("_", "-") in NOT_IN_A_POINT:
            raise StudyError(
                f"{path}: {name} cannot be set in a study's options or axes (the study sets the robot "
                "and seeds; it runs lockstep points in process; points write only into its folder)"
            )
    axes: list[tuple[str, tuple[Any, ...]]] = []
    for name, values in axes_in.items():
        if not isinstance(values, list) or not values:
            raise StudyError(f"{path}: axis {name} must be a non-empty list of values, got {quoted(values)}")
        axes.append((str(name), tuple(values)))
    count = len(seeds_in)
    for _, values in axes:
        count *= len(values)
    if count > MAX_POINTS:
        raise StudyError(f"{path}: {count:,} points; a study holds at most {MAX_POINTS:,}")
    try:
        mapping_arguments(options, f"{where}: options", command, NOT_IN_A_POINT)  # the options alone, named as such
    except DicError as exc:
        raise StudyError(str(exc)) from None
    points = []
    combos = itertools.product(*(values for _, values in axes), seeds_in)
    for index, combo in enumerate(combos):
        *values, seed = combo
        chosen = dict(zip((n for n, _ in axes), values, strict=True))
        label = StudyPoint(index, tuple(chosen.items()), seed, (), "").label()
        at = f"{where}: point {index} ({label})"
        try:
            argv = (
                "--robot",
                robot,
                *mapping_arguments(_point_options(options, chosen), at, command, NOT_IN_A_POINT, base=path.parent),
                f"--seed={seed}",
            )
            args, cfg = parse_point(experiment, argv)
            check_point(experiment, args, cfg)
        except DicError as exc:
            text = str(exc)
            raise StudyError(text if text.startswith(at) else f"{at}: {text}") from None
        if cfg.mode != "lockstep" and experiment == "delay-margin":
            raise StudyError(f"{at}: a delay-margin point sweeps lockstep runs; it has no real-time form")
        key = point_key(experiment, cfg, experiment_params(experiment, args))
        points.append(StudyPoint(index, tuple(chosen.items()), seed, argv, key, cfg.mode == "realtime"))
    return Study(path, experiment, robot, dict(options), tuple(axes), tuple(seeds_in), tuple(points))
