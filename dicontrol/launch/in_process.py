"""The whole system in one process: the real parts on the in-memory bus, stepped in lockstep.

Orchestrator, plant and one AgentPart per joint, exactly the classes the
processes run, talk over a MemoryNetwork; this driver runs the same lockstep
steps as the distributed drivers (plant/lockstep_step.py, joint_agent/lockstep_step.py)
in one thread, so a distributed lockstep run and an in-process run of one
configuration produce the same trajectory, bit for bit (tested), impairments
included. Fast tests of the logic and the benchmark's reference use it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from dicontrol.bus.impaired_bus import impaired_for
from dicontrol.bus.memory_bus import InProcessStall, MemoryNetwork
from dicontrol.common.errors import ConfigError
from dicontrol.config.system_config import SystemConfig
from joint_agent.agent_part import AgentPart
from joint_agent.lockstep_step import AgentLockstepStep
from orchestrator.orchestrator_part import Orchestrator
from plant.lockstep_step import plant_lockstep_step
from plant.plant_part import PlantPart


class InProcessSystem:
    """Orchestrator + plant + agents on one MemoryNetwork; ``step()`` runs one lockstep control step."""

    def __init__(self, cfg: SystemConfig) -> None:
        if cfg.mode != "lockstep":
            raise ConfigError(
                f"the in-process run is lockstep only; mode {cfg.mode!r} needs the processes (`dic up --mode realtime`)"
            )
        self.cfg = cfg
        self.network = MemoryNetwork()
        self.orchestrator = Orchestrator(self.network.bus("orchestrator"), cfg)
        self.plant = PlantPart(impaired_for(self.network.bus("plant"), cfg, "plant"), cfg)
        self.agents = []
        for i in range(len(cfg.q0)):
            bus = impaired_for(self.network.bus(f"agent{i}"), cfg, f"agent{i}")
            agent = AgentPart(bus, cfg, i)
            agent.announce()
            self.agents.append(agent)
        for agent in self.agents:
            agent.fetch_rows()
        self.network.pump()

    @property
    def sim(self) -> Any:
        return self.plant.sim

    def step(self) -> None:
        """Run lockstep step k: the plant's step (plant/lockstep_step.py), every agent answering its sensing
        with its own step (joint_agent/lockstep_step.py), passed over in turn until each has answered."""
        net = self.network
        plant_lockstep_step(
            self.plant, answered=self._agents_answer, received=net.pump, await_commands=self._commands_in
        )

    def _agents_answer(self, k: int) -> None:
        """Every agent's step k, each finished as soon as its needs are met; raise if none can progress."""
        net = self.network
        waiting = list(self.agents)
        steps: dict[int, AgentLockstepStep] = {}
        while waiting:
            net.pump()
            still = []
            progress = False
            for agent in waiting:
                step = steps.get(agent.joint)
                if step is None:
                    step = steps[agent.joint] = AgentLockstepStep(agent, k)
                    progress = progress or step.published
                else:
                    step.received()
                if step.unmet():
                    still.append(agent)
                else:
                    step.finish()
            if len(still) == len(waiting) and not progress:
                needs = {a.name: [n.describe() for n in a.unmet(k)] for a in still}
                raise InProcessStall(f"step {k}: agents wait for what no part will send: {needs}")
            waiting = still
        net.pump()

    def _commands_in(self, k: int) -> None:
        missing = self.plant.commands_through(k)
        if missing:
            raise InProcessStall(f"step {k}: no command from joints {missing}")

    def run(self, steps: int, on_step: Callable[[InProcessSystem], None] | None = None) -> None:
        for _ in range(steps):
            self.step()
            if on_step is not None:
                on_step(self)
