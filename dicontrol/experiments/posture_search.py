"""`dic optimize-posture`: the posture on the self-motion through q0 that best serves the augmented task, as a
value the command prints (as text, or as JSON with ``--json``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dicontrol.common.errors import DicError
from dicontrol.config.system_config import SystemConfig
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot
from orchestrator.posture import PostureChoice, optimize_posture


@dataclass(frozen=True)
class PostureSearch:
    """One search of the self-motion.

    Attributes:
        robot: The arm searched.
        stiffness: The task stiffness K_x the objectives are taken at, in task order (SI).
        free_coordinate: The name of the coordinate the self-motion moves (the arm's extra one).
        objective: What was minimized: "pd-error" or "coupling".
        choice: The postures [rad] and both objectives [-], before and after.
    """

    robot: str
    stiffness: tuple[float, ...]
    free_coordinate: str
    objective: str
    choice: PostureChoice

    def _side(self, side: str) -> tuple[np.ndarray, float, float, float]:
        c = self.choice
        if side == "before":
            return c.q_before, c.extra_before, c.coupling_before, c.pd_error_before
        return c.q_after, c.extra_after, c.coupling_after, c.pd_error_after

    def to_dict(self) -> dict[str, Any]:
        """What ``--json`` prints."""
        out: dict[str, Any] = {
            "robot": self.robot,
            "stiffness": list(self.stiffness),
            "free_coordinate": self.free_coordinate,
            "objective": self.objective,
        }
        for side in ("before", "after"):
            q, extra, coupling, pd_error = self._side(side)
            out[side] = {
                "q": q.tolist(),
                self.free_coordinate: extra,
                "coupling_index": coupling,
                "pd_only_error": pd_error,
            }
        return out

    def summary(self) -> str:
        """What the command prints without ``--json``: both postures, and the command that measures the new one."""
        lines = [f"{self.robot}: end effector held, {self.free_coordinate} free, minimizing {self.objective}"]
        for side in ("before", "after"):
            q, extra, coupling, pd_error = self._side(side)
            lines.append(
                f"  {side:6s} q = {np.round(q, 4).tolist()} ({self.free_coordinate} = {extra:.4f}): coupling index "
                f"{coupling:.3f}, PD-only stiffness error {100 * pd_error:.1f} %"
            )
        q0 = ",".join(f"{v:.4f}" for v in self.choice.q_after)
        lines.append(f"  measure it: dic experiment static-stiffness --robot {self.robot} --q0={q0}")
        return "\n".join(lines)


def search_posture(cfg: SystemConfig, objective: str, max_condition: float) -> PostureSearch:
    """Search the self-motion through ``cfg.q0`` for the posture minimizing ``objective`` at ``cfg.stiffness``,
    J's condition number at most ``max_condition`` [-] on the way.

    DicError for a setting the search does not apply to (it searches postures of the augmented task) or a
    ``max_condition`` not above 1.
    """
    if not max_condition > 1.0:
        raise DicError(f"--max-condition must be > 1, got {max_condition:g}")
    for flag, given in (
        ("--redundancy nullspace", cfg.redundancy != "augmented"),
        ("--inertia", cfg.inertia),
        ("--peer-hold", cfg.peer_hold != "zero"),
        ("--no-decoupler", not cfg.decoupler),
    ):
        if given:
            raise DicError(f"{flag} does not apply to optimize-posture: it searches postures of the augmented task")
    spec = get_robot(cfg.robot)
    choice = optimize_posture(
        ArmModel(spec), np.array(cfg.q0), cfg.stiffness, objective=objective, max_condition=max_condition
    )
    return PostureSearch(cfg.robot, tuple(cfg.stiffness), spec.extra or "extra", objective, choice)
