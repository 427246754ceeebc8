"""example-robot-data's URDFs, for the tests of imported arms (the `arms` extra: `pip install -e '.[arms]'`,
which ./setup.sh tries)."""

from pathlib import Path

import pytest


def robots_dir() -> Path | None:
    """Where example-robot-data keeps its robots, or None when it is not installed."""
    import importlib.metadata as md

    try:
        root = Path(
            str(md.distribution("example-robot-data").locate_file("cmeel.prefix/share/example-robot-data/robots"))
        )
    except md.PackageNotFoundError:
        return None
    return root if root.is_dir() else None


@pytest.fixture(scope="session")
def robots() -> Path:
    root = robots_dir()
    if root is None:
        pytest.skip(
            "example-robot-data is not installed (pip install -e '.[arms]'; ./setup.sh tries it): the "
            "published URDFs these tests import"
        )
    return root
