"""Everything in one process, same pieces, no bus: a reference for tests and benchmarks.

The plant, one AgentCore per joint and the gain schedule are stepped with the
lockstep rules of the distributed system, so a distributed run and a local
run of one configuration must produce the same trajectory.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from dic_common.arm_model import ArmModel
from dic_common.config import SystemConfig
from dic_common.robots import get_robot
from dic_common.wire import Sense
from joint_agent.agent_core import AgentCore
from joint_agent.gravity import make_gravity
from orchestrator.gain_schedule import Desired, basis_step, gain_rows
from plant.simulation import ArmSimulation


class LocalSystem:
    """Plant + agents + scheduler stepped in one loop."""

    def __init__(self, cfg: SystemConfig) -> None:
        self.cfg = cfg
        spec = get_robot(cfg.robot)
        self.model = ArmModel(spec)
        self.sim = ArmSimulation(cfg)
        self.desired = Desired.from_config(cfg)
        self.agents = [
            AgentCore(cfg, i, make_gravity(ArmModel(spec), i), float(self.sim.torque_limits[i]))
            for i in range(spec.joints)
        ]
        self.version = 1
        for row in gain_rows(self.model, self.desired, np.array(cfg.start_posture), self.version, 0, cfg.dt):
            self.agents[row.joint].offer_row(row)

    def step(self) -> None:
        cfg, sim = self.cfg, self.sim
        k = sim.k
        q, dq, tau = sim.sense()
        u = np.zeros(sim.n)
        published = []
        for i, agent in enumerate(self.agents):
            cmd, angle = agent.step(Sense(k, sim.t, float(q[i]), float(dq[i]), float(tau[i])))
            u[i] = cmd.u
            if angle is not None:
                published.append((i, angle))
        for i, angle in published:
            for j, other in enumerate(self.agents):
                if j != i:
                    other.offer_angle(i, angle)
        S = cfg.schedule_period_steps
        nxt = (k // S + 1) * S
        if published and k == basis_step(cfg, nxt):
            self.version += 1
            posture = np.array([a.q for _, a in sorted(published, key=lambda p: p[0])])
            for row in gain_rows(self.model, self.desired, posture, self.version, nxt, cfg.dt):
                self.agents[row.joint].offer_row(row)
        sim.step(u)

    def run(self, steps: int, on_step: Callable[[LocalSystem], None] | None = None) -> None:
        for _ in range(steps):
            self.step()
            if on_step is not None:
                on_step(self)
