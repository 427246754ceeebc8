"""An agent's lockstep step, written once: its driver (joint_agent/drivers.py) and the in-process run use it.

Step k, once sensing k has come: release what the links hold for k; with the PD in the drive, publish
the angle first (the peers need it for this same step); then, once every need of step k is met (the
gain row in force, the peers' samples), compute and send the command. How long to wait for the needs,
and what to do meanwhile, is the caller's: a driver waits on the transport with a deadline, the
in-process run steps the other agents.
"""

from __future__ import annotations

from joint_agent.agent_core import Need
from joint_agent.agent_part import AgentPart


class AgentLockstepStep:
    """Agent ``agent``'s lockstep step ``k``, begun: what the links hold for k released, the drive's angle out.

    Attributes:
        published: Whether beginning it sent something the peers may need (the drive split's angle).
    """

    def __init__(self, agent: AgentPart, k: int) -> None:
        self.agent, self.k = agent, k
        agent.bus.advance_to_step(k)
        self._sense = agent.sensed(k) if agent.drive_mode else None  # drive mode: the angle goes out first
        self.published = agent.drive_mode

    def unmet(self) -> list[Need]:
        """What step k still waits for (empty: it can be finished)."""
        return self.agent.unmet(self.k)

    def received(self) -> None:
        """Something has come since: release what the links hold for k."""
        self.agent.bus.advance_to_step(self.k)

    def finish(self) -> None:
        """Compute and send step k's command (its needs met, or given up on: held values are used)."""
        if self.agent.drive_mode:
            self.agent.send_drive(self.k, self._sense)
        else:
            self.agent.step_lockstep(self.k)
