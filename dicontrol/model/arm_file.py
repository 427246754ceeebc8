"""An arm's settings file (``N.yaml``, written by ``dic import-model``): a catalogue entry of one's own.

Every command that takes ``--robot NAME`` takes ``--robot FILE.yaml`` as well. The file names its model
file (relative to itself), the end-effector site, the task coordinates, q0 [rad], the default stiffness
[N/m, N m/rad], the joints held locked, each joint's velocity limit [rad/s], and which of these values
the importer assumed rather than read (kept for people; the parts do not read ``assumed`` or
``imported``).
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

from dicontrol.common.bounded_yaml import load_yaml
from dicontrol.common.errors import ConfigError, ModelError, quoted
from dicontrol.model.robot_spec import RobotSpec

SUFFIXES = (".yaml", ".yml")
REQUIRED = ("name", "model", "ee_site", "task", "q0", "stiffness")
OPTIONAL = ("extra", "locked", "max_velocity", "source", "assumed", "imported")


def is_arm_file(robot: str) -> bool:
    """Whether a ``--robot`` value names a settings file rather than a catalogue arm."""
    return robot.lower().endswith(SUFFIXES)


def _numbers(data: dict[str, Any], key: str, path: Path) -> tuple[float, ...]:
    value = data[key]
    if not isinstance(value, list) or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise ModelError(f"{path}: {key} must be a list of numbers, not {quoted(value)}")
    return tuple(float(v) for v in value)


def _names(data: dict[str, Any], key: str, path: Path) -> tuple[str, ...]:
    value = data.get(key) or []
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ModelError(f"{path}: {key} must be a list of names, not {quoted(value)}")
    return tuple(value)


def spec_from_dict(data: Any, path: Path) -> RobotSpec:
    """The RobotSpec a settings file's content describes; ModelError naming the key at fault."""
    if not isinstance(data, dict):
        raise ModelError(f"{path}: an arm's settings are a mapping of {', '.join(REQUIRED)}, not {type(data).__name__}")
    missing = [k for k in REQUIRED if k not in data]
    unknown = sorted(set(data) - set(REQUIRED) - set(OPTIONAL))
    if missing or unknown:
        raise ModelError(
            f"{path}: "
            + "; ".join(
                ([f"missing {', '.join(missing)}"] if missing else [])
                + ([f"unknown keys {unknown}"] if unknown else [])
            )
            + f" (keys: {', '.join(REQUIRED + OPTIONAL)})"
        )
    for key in ("name", "model", "ee_site"):
        if not isinstance(data[key], str) or not data[key]:
            raise ModelError(f"{path}: {key} must be a name, not {quoted(data[key])}")
    if not data["name"].replace("-", "").replace("_", "").isalnum():
        raise ModelError(f"{path}: name {quoted(data['name'])} must be letters, digits, '-' and '_' (it names folders)")
    if data.get("extra") is not None and not isinstance(data["extra"], str):
        raise ModelError(f"{path}: extra must be a task coordinate's name or null, not {quoted(data['extra'])}")
    model = (path.parent / data["model"]).resolve()
    if not model.is_file():
        raise ModelError(f"{path}: its model file {model} does not exist (copy it beside {path.name})")
    max_velocity = _numbers(data, "max_velocity", path) if data.get("max_velocity") is not None else None
    return RobotSpec(
        name=data["name"],
        model_path=model,
        ee_site=data["ee_site"],
        task=_names(data, "task", path),
        q0=_numbers(data, "q0", path),
        stiffness=_numbers(data, "stiffness", path),
        extra=data.get("extra"),
        locked=_names(data, "locked", path),
        source=str(data.get("source") or f"settings file {path.name}"),
        max_velocity=max_velocity,
    )


@functools.lru_cache(maxsize=16)
def _read(path: Path, mtime_ns: int) -> RobotSpec:
    import yaml

    try:
        data = load_yaml(path.read_bytes().decode())
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"cannot read the arm settings file {path}: {exc}") from None
    except yaml.YAMLError as exc:
        raise ModelError(f"{path} is not valid YAML: {exc}") from None
    return spec_from_dict(data, path)


def read_arm_file(robot: str) -> RobotSpec:
    """The RobotSpec of the settings file ``robot`` (a path, relative to the working directory)."""
    try:
        path = Path(robot).expanduser().resolve()
        mtime = path.stat().st_mtime_ns
    except (OSError, RuntimeError):
        raise ConfigError(
            f"no arm settings file {robot} on this host (write one with `dic import-model`, or copy "
            f"it and its model file here)"
        ) from None
    return _read(path, mtime)


def write_arm_file(path: Path, spec: RobotSpec, assumed: dict[str, Any], imported: dict[str, Any]) -> None:
    """Write ``spec`` as a settings file at ``path``, its model named relative to the file."""
    import yaml

    data: dict[str, Any] = {
        "name": spec.name,
        "model": Path(spec.model_path).resolve().relative_to(path.parent.resolve()).as_posix(),
        "ee_site": spec.ee_site,
        "task": list(spec.task),
        "extra": spec.extra,
        "q0": list(spec.q0),
        "stiffness": list(spec.stiffness),
        "locked": list(spec.locked),
        "max_velocity": None if spec.max_velocity is None else list(spec.max_velocity),
        "source": spec.source,
        "assumed": assumed,
        "imported": imported,
    }
    header = (
        f"# {spec.name}: an arm's settings for dic (`dic up --robot {path.name}`), written by dic import-model.\n"
        "# q0 [rad]; stiffness [N/m] for x, y, z, [N m/rad] for rotations and joint angles; max_velocity "
        "[rad/s].\n"
    )
    path.write_text(header + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110))


MAX_SERVED_BYTES = 1_000_000  # a settings file and its model, served with the configuration


def served_files(robot: str) -> dict[str, Any] | None:
    """The settings file and its one model file, for the orchestrator to serve with the configuration:
    ``{"settings": {"name", "text"}, "model": {"name", "text"}}`` (the files' exact UTF-8 text); None when
    ``robot`` is not a settings file, its model is not a single file beside it (includes or assets: those are
    copied by hand), they are not UTF-8, or they are big."""
    if not is_arm_file(robot):
        return None
    from dicontrol.model.mujoco_model import model_files

    path = Path(robot).expanduser().resolve()
    spec = read_arm_file(robot)
    if model_files(spec.model_path) != [spec.model_path] or spec.model_path.parent != path.parent:
        return None
    try:
        settings, model = path.read_bytes().decode(), spec.model_path.read_bytes().decode()
    except (OSError, UnicodeDecodeError):
        return None
    if len(settings) + len(model) > MAX_SERVED_BYTES:
        return None
    return {"settings": {"name": path.name, "text": settings}, "model": {"name": spec.model_path.name, "text": model}}


def _served_copy(served: Any, robot: str, part: str) -> tuple[str, str, str, str]:
    """(settings name, settings text, model name, model text) of a served copy, each checked."""

    def refuse(why: str) -> ConfigError:
        return ConfigError(f"{part}: the orchestrator's copy of {robot} is refused: {why}")

    try:
        names = [served[k]["name"] for k in ("settings", "model")]
        texts = [served[k]["text"] for k in ("settings", "model")]
    except (KeyError, TypeError):
        raise refuse("it is not a map of settings and model, each with a name and a text") from None
    if not all(isinstance(v, str) for v in names + texts):
        raise refuse("its names and texts must be text")
    size = sum(len(t) for t in texts)
    if size > MAX_SERVED_BYTES:  # as the orchestrator serves no more: checked on receipt too
        raise refuse(f"its files hold {size:,} characters, more than the {MAX_SERVED_BYTES:,} a served copy may")
    settings, model = names
    if not (
        is_arm_file(settings)
        and model.endswith(".xml")
        and settings != model
        and all(n and Path(n).name == n and not n.startswith(".") for n in names)
    ):
        raise refuse(f"it names the files {names}: a settings file FILE.yaml and a model FILE.xml beside it")
    import yaml

    try:
        data = load_yaml(texts[0])
    except yaml.YAMLError as exc:
        raise refuse(f"its settings are not valid YAML: {exc}") from None
    if not isinstance(data, dict) or data.get("model") != model:
        raise refuse(
            f"its settings name the model {quoted(data.get('model') if isinstance(data, dict) else None)}, "
            f"not the file {quoted(model)} served beside them"
        )
    return settings, texts[0], model, texts[1]


def local_robot(robot: str, served: Any, part: str) -> str:
    """The ``--robot`` value this host uses for the served ``robot``: itself when this host has the file, else
    the served copy written into the model cache (dicontrol.model.model_cache), else a ConfigError naming
    the files to copy. The caller checks the model hash afterwards."""
    if not is_arm_file(robot):
        return robot
    try:
        here = Path(robot).expanduser().is_file()
    except (RuntimeError, OSError):
        here = False
    if here:
        return robot
    if served is None:
        raise ConfigError(
            f"{part}: this host has no {robot}, the arm's settings file, and the orchestrator serves no "
            f"copy (its model is not one file beside it): copy {robot} and its model file here"
        )
    import hashlib

    from dicontrol.model.model_cache import cache_folder, write_atomic
    from dicontrol.model.mujoco_model import model_files

    settings, settings_text, model, model_text = _served_copy(served, robot, part)
    digest = hashlib.sha256(f"{settings}\0{settings_text}\0{model}\0{model_text}".encode()).hexdigest()[:16]
    folder = cache_folder(f"arm-{digest}")
    write_atomic(folder / model, model_text.encode())
    write_atomic(folder / settings, settings_text.encode())
    try:
        files = model_files(folder / model)
    except ModelError as exc:
        raise ConfigError(f"{part}: the orchestrator's copy of {robot} is refused: {exc}") from None
    if files != [(folder / model).resolve()]:
        raise ConfigError(
            f"{part}: the orchestrator's copy of {robot} is refused: its model names other files "
            f"({', '.join(map(str, files[1:]))})"
        )
    return str(folder / settings)
