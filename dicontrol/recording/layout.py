"""A Foxglove layout for recordings and the live view (docs/foxglove-layout.json), built with the Foxglove
SDK's own layout types (``foxglove.layouts``): the whole arm in the 3D panel (/scene's geometry and arrows
on /tf's frames, the equilibrium frame), the joint angles, the forces (the surfaces' push, the torque
sensors' estimate, the applied wrench) and the parts' log lines.

``python -m dicontrol.recording.layout > docs/foxglove-layout.json`` writes it; a test checks the file is
this module's and that every topic it names is one the recorder writes.
"""

from __future__ import annotations

import json

import foxglove.layouts as fl

MAX_JOINTS_PLOTTED = 7
AXES = ("x", "y", "z")


def layout() -> fl.Layout:
    """The layout (module docstring)."""
    scene = fl.ThreeDeePanel(
        title="arm (/scene on /tf)",
        config=fl.ThreeDeeConfig(
            follow_tf="world",
            topics={"/scene": fl.BaseRendererSceneUpdateTopicSettings(visible=True)},
            camera_state=fl.ThreeDeeCameraState(
                distance=2.5, perspective=True, phi=60.0, target=(0.3, 0.0, 0.4), theta_offset=45.0
            ),
        ),
    )
    joints = fl.PlotPanel(
        title="joint angles [rad]",
        config=fl.PlotConfig(
            paths=[
                fl.PlotSeries(value=f"/joint_states.joints[{i}].position", label=f"joint {i}", enabled=True)
                for i in range(MAX_JOINTS_PLOTTED)
            ],
            show_legend=True,
        ),
    )
    forces = fl.PlotPanel(
        title="force on the tip [N]",
        config=fl.PlotConfig(
            paths=[
                *[
                    fl.PlotSeries(value=f"/contact.force[{i}]", label=f"surface {a}", enabled=True)
                    for i, a in enumerate(AXES)
                ],
                *[
                    fl.PlotSeries(
                        value=f"/wrench_estimate.force[{i}]", label=f"estimated {a}", enabled=True, line_style="dashed"
                    )
                    for i, a in enumerate(AXES)
                ],
                *[
                    fl.PlotSeries(value=f"/wrench.force[{i}]", label=f"applied {a}", enabled=True, line_style="dotted")
                    for i, a in enumerate(AXES)
                ],
            ],
            show_legend=True,
        ),
    )
    logs = fl.LogPanel(title="log", config=fl.LogConfig(topic_to_render="/log"))
    side = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(proportion=0.35, content=joints),
            fl.SplitItem(proportion=0.35, content=forces),
            fl.SplitItem(proportion=0.3, content=logs),
        ],
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[fl.SplitItem(proportion=0.6, content=scene), fl.SplitItem(proportion=0.4, content=side)],
        )
    )


def layout_json() -> str:
    """The layout as the JSON Foxglove imports, indented."""
    return json.dumps(json.loads(layout().to_json()), indent=2) + "\n"


if __name__ == "__main__":
    print(layout_json(), end="")
