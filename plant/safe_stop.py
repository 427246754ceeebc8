"""The plant's safe stop: a joint beyond its velocity limit stops the whole arm, and it stays stopped.

As a robot's own controller does (libfranka's reflexes), the check lives
with the actuators, not with the agents that command them: whatever the agents
or the network do, a joint faster than its limit engages every joint's
holding brake. The brake is simulated as a large viscous damping on every
joint (integrated implicitly by MuJoCo, so it is stable at any value) with
the actuators holding the gravity torque of the posture where the stop
began; commands are received and counted but no longer applied. The stop is
latched: a new plant (`dic plant`, or `dic up` again) releases it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

BRAKE_DAMPING = 1e4  # [N m s/rad]: gravity of a few tens of N m lets the arm creep by mrad/s at most


@dataclass(frozen=True)
class Violation:
    """Why the arm stopped: joint ``joint`` moved at ``velocity`` [rad/s], beyond ``limit`` [rad/s], at step k."""

    k: int
    joint: int
    velocity: float
    limit: float

    def to_dict(self) -> dict[str, Any]:
        return {"step": self.k, "joint": self.joint, "velocity_rad_s": self.velocity, "limit_rad_s": self.limit}


def velocity_violation(k: int, dq: np.ndarray, limits: np.ndarray) -> Violation | None:
    """The fastest joint beyond its limit, or None.

    Args:
        k: The step the velocities belong to.
        dq: Joint velocities [rad/s], shape (n,).
        limits: Velocity limits [rad/s], shape (n,).
    """
    excess = np.abs(dq) / limits
    i = int(np.argmax(excess))
    if excess[i] <= 1.0:
        return None
    return Violation(k, i, float(dq[i]), float(limits[i]))
