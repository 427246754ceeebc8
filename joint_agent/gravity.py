"""Gravity compensation for one joint, G_i(theta) from the shared model file (eq. 10)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from dicontrol.model.arm_model import ArmModel


def make_gravity(model: ArmModel, joint: int) -> Callable[[Sequence[float]], float]:
    """Return q -> G_joint(q) [N m] for q [rad], shape (n,)."""

    def gravity(q: Sequence[float]) -> float:
        return float(model.gravity(np.asarray(q, dtype=float))[joint])

    return gravity
