"""The folder where a process keeps model files it writes (synthetic chains, arms' files served by an
orchestrator): private to the user, written atomically.

``$DIC_MODEL_CACHE`` if set, else ``$XDG_CACHE_HOME/dic/models`` (``~/.cache/dic/models``), else, where
there is no home to write to (a container's user), ``dic-models-<uid>`` in the temporary folder. The
folder is made with mode 0700, and one that another user owns is refused: a shared folder would let
another user swap a model between its check and its use.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from dicontrol.common.errors import ConfigError


def cache_folder(sub: str = "") -> Path:
    """The cache folder (or its sub-folder ``sub``), made if missing; ConfigError if it is not this user's."""
    env = os.environ.get("DIC_MODEL_CACHE")
    candidates = [Path(env)] if env else []
    if not env:
        xdg = os.environ.get("XDG_CACHE_HOME")
        try:
            candidates.append((Path(xdg) if xdg else Path.home() / ".cache") / "dic" / "models")
        except RuntimeError:  # no home directory
            pass
        candidates.append(Path(tempfile.gettempdir()) / f"dic-models-{os.getuid()}")
    for base in candidates:
        folder = base / sub if sub else base
        try:
            folder.mkdir(parents=True, exist_ok=True, mode=0o700)
        except OSError:
            continue
        info = folder.stat()
        if info.st_uid != os.getuid():
            raise ConfigError(
                f"the model cache {folder} belongs to another user: set DIC_MODEL_CACHE to a folder of your own"
            )
        return folder
    raise ConfigError(
        f"no model cache folder can be made (tried {', '.join(map(str, candidates))}): set DIC_MODEL_CACHE"
    )


def write_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` unless it already holds it; a reader never sees half a file."""
    try:
        if path.read_bytes() == data:
            return
    except OSError:
        pass
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
