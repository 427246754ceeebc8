"""The report's picture of an arm: drawn where the machine has an OpenGL backend, else the reason."""

import pytest

from dicontrol.experiments.arm_picture import installed_backends, render_arm


def test_an_arm_is_drawn_where_a_backend_is_installed(tmp_path):
    """A machine with EGL or OSMesa must draw the arm; one with neither skips, naming each backend's reason."""
    installed = installed_backends()
    picture, how = render_arm("planar3r", tmp_path / "arm.png")
    if not installed:
        assert picture is None and "egl:" in how and "osmesa:" in how  # the report says why, per backend
        pytest.skip(f"no OpenGL backend for MuJoCo's renderer is installed (libegl1 or libosmesa6): {how}")
    assert picture is not None, f"{', '.join(installed)} installed, yet no picture: {how}"
    import matplotlib.image

    image = matplotlib.image.imread(picture)
    assert image.shape[:2] == (480, 640) and how in ("egl", "osmesa")
    lit = (image[..., :3].max(axis=2) > 0.3).mean()
    assert 0.005 < lit < 0.5  # the arm, not an empty or a blank frame


def test_a_robot_that_does_not_exist_gives_a_reason_not_a_crash(tmp_path):
    """A robot that does not exist gives no picture and a reason naming it, not an exception."""
    picture, how = render_arm("no-such-arm", tmp_path / "arm.png")
    assert picture is None and "no-such-arm" in how
