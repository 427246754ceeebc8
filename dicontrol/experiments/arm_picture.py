"""A picture of an arm at its start posture, from MuJoCo's offscreen renderer, for the report.

The renderer needs an OpenGL backend without a screen: EGL or OSMesa (Debian's libegl1 and
libgl1-mesa-dri, or libosmesa6). Which one MuJoCo uses is fixed when it is imported (MUJOCO_GL), so
the picture is made in a child process per backend tried; where none works, the reason is returned
instead, and the report says so.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from dicontrol.launch.import_path import with_import_path

BACKENDS = ("egl", "osmesa")
LIBRARIES = {"egl": "EGL", "osmesa": "OSMesa"}  # what each backend loads (Debian: libegl1, libosmesa6)


def installed_backends() -> list[str]:
    """The backends whose library this machine has (found by the dynamic loader's search)."""
    import ctypes.util

    return [b for b in BACKENDS if ctypes.util.find_library(LIBRARIES[b]) is not None]


WIDTH, HEIGHT = 640, 480


def render_arm(robot: str, out: Path, timeout_s: float = 60.0) -> tuple[Path | None, str]:
    """Render ``robot`` at its start posture into ``out`` (PNG).

    Returns (the picture, the backend used) or (None, why there is none).
    """
    reasons = []
    for backend in BACKENDS:
        env = with_import_path(dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend))
        try:
            res = subprocess.run(
                [sys.executable, "-m", "dicontrol.experiments.arm_picture", robot, str(out)],
                env=env,
                capture_output=True,
                text=True,
                timeout=timeout_s,
            )
        except subprocess.TimeoutExpired:
            reasons.append(f"{backend}: no picture within {timeout_s:.0f} s")
            continue
        if res.returncode == 0 and out.is_file():
            return out, backend
        last = (res.stderr.strip().splitlines() or ["failed without a message"])[-1]
        reasons.append(f"{backend}: {last}")
    return None, "; ".join(reasons)


def _render(robot: str, out: Path) -> None:
    """In the child process: MUJOCO_GL is set; draw the arm (lit, coloured) from a free camera."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import mujoco

    from dicontrol.model.mujoco_model import load_mujoco_model
    from dicontrol.model.robots import get_robot
    from orchestrator.resolve import resolve_config

    cfg = resolve_config(robot)
    model = load_mujoco_model(get_robot(robot))
    model.vis.headlight.ambient[:] = 0.5
    model.vis.headlight.diffuse[:] = 0.8
    model.geom_rgba[:, :3] = (0.85, 0.55, 0.2)
    data = mujoco.MjData(model)
    data.qpos[:] = cfg.start_posture
    mujoco.mj_forward(model, data)
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = model.stat.center
    camera.distance = 1.3 * model.stat.extent
    planar = all(model.jnt_axis[j][1] != 0 for j in range(model.njnt))  # every axis along y: the x-z plane
    camera.azimuth = 90.0 if planar else 135.0  # planar arms face on, x to the right
    camera.elevation = 0.0 if planar else -20.0
    with mujoco.Renderer(model, HEIGHT, WIDTH) as renderer:
        renderer.update_scene(data, camera=camera)
        image = renderer.render()
    if image.max() == 0:
        raise RuntimeError("the renderer drew nothing")
    plt.imsave(out, image)


if __name__ == "__main__":
    _render(sys.argv[1], Path(sys.argv[2]))
