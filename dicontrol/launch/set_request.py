"""`dic set`'s work: a change of a running arm's impedance or equilibrium, checked, then made at once or as a
path of poses paced by the arm's simulated time (the command line parses the flags and prints the replies)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from dicontrol.common.errors import DicError

STATE_WAIT_S = 10.0  # how long to wait for the arm's newest state before the next pose of a path [s]
PATH_WAIT_BASE_S = 60.0  # ... and for the simulation to run the interval between poses: this, plus ...
PATH_WAIT_PER_SIM_S = 10.0  # ... this many wall seconds per simulated second of the interval (a slow arm)


@dataclass(frozen=True)
class SetRequest:
    """What `dic set` asks of the orchestrator.

    Attributes:
        stiffness, damping: Diagonal K_x and B_x in task order, SI, or None to keep them.
        q0: The equilibrium posture [rad], or None.
        decoupler: Switch the decoupler on or off, or None to keep it.
        poses: End-effector equilibria, each a position [m] and optionally a world-frame rotation vector [rad];
            more than one is a path, one every ``every_s``.
        every_s: Simulated seconds between the poses of a path [s].
    """

    stiffness: tuple[float, ...] | None = None
    damping: tuple[float, ...] | None = None
    q0: tuple[float, ...] | None = None
    decoupler: bool | None = None
    poses: tuple[tuple[float, ...], ...] = ()
    every_s: float = 2.0

    def __post_init__(self) -> None:
        if not self.changes() and not self.poses:
            raise DicError("dic set needs at least one of --stiffness, --damping, --q0, --pose, --decoupler")
        if self.poses and self.q0 is not None:
            raise DicError("give --pose or --q0, not both: each says where the equilibrium goes")
        for pose in self.poses:
            if len(pose) not in (3, 6):
                raise DicError(f"--pose takes 3 numbers (x, y, z, m) or 6 (and rx, ry, rz, rad), got {list(pose)}")
        if len(self.poses) > 1 and not (self.every_s > 0):
            raise DicError(f"--every must be positive, got {self.every_s}")

    def changes(self) -> dict[str, Any]:
        """The request's fields other than the poses, as the orchestrator's set request names them."""
        out: dict[str, Any] = {
            name: list(value)
            for name, value in (("stiffness", self.stiffness), ("damping", self.damping), ("q0", self.q0))
            if value is not None
        }
        if self.decoupler is not None:
            out["decoupler"] = self.decoupler
        return out


def apply_set(client: Any, req: SetRequest, on_reply: Callable[[dict[str, Any], list[float] | None], None]) -> None:
    """Make ``req`` on the arm ``client`` reaches (a SystemClient watching the state when there is a path):
    the changes with the first pose, each later pose once the simulation has run ``every_s`` more; each
    reply, with its pose (None without poses), goes to ``on_reply``. The orchestrator's refusal raises."""
    if not req.poses:
        on_reply(client.set(**req.changes()), None)
        return
    t_next = None
    for i, pose in enumerate(req.poses):
        if t_next is not None:  # a path: the next pose once the simulation has run every_s seconds more
            client.wait_sim_time(t_next, timeout_s=PATH_WAIT_BASE_S + PATH_WAIT_PER_SIM_S * req.every_s)
        reply = client.set(**req.changes(), pose=list(pose)) if i == 0 else client.set(pose=list(pose))
        on_reply(reply, list(pose))
        if i + 1 < len(req.poses):
            t_next = client.wait_pair(0, timeout_s=STATE_WAIT_S)[0].t + req.every_s
