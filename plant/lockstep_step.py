"""The plant's lockstep step, written once: its driver (plant/drivers.py) and the in-process run use it.

Step k: publish sensing k (to the agents where they sense at k: every step, or once a command period
with the drives; otherwise to observers only), let the agents answer, wait until every command that
applies at k has gone through its link, release what the links hold for k, integrate. How the agents
are reached and how the plant waits are the caller's: a driver waits on the transport and resends,
the in-process run steps the agents itself and raises when nothing can come.
"""

from __future__ import annotations

from collections.abc import Callable

from plant.plant_part import PlantPart


def _nothing(*_: object) -> None:
    return None


def plant_lockstep_step(
    plant: PlantPart,
    *,
    answered: Callable[[int], object],
    received: Callable[[], object],
    await_commands: Callable[[int], object],
    mark: Callable[[str, int], None] = _nothing,
) -> int:
    """Run the plant's lockstep step ``plant.k``; return that step's index (the plant is then at k + 1).

    Args:
        answered: Called with k right after sensing k went to the agents: they answer it (a driver notes
            what to resend; the in-process run steps the agents and delivers their messages).
        received: Called where the agents do not sense at k (the drives run on the commands in force):
            take in what has come meanwhile.
        await_commands: Called with k where commands apply at k; returns once ``plant.commands_through(k)``
            is empty, or raises.
        mark: A hop trace's ``mark(name, k)`` (dicontrol/runtime/hop_trace.py).
    """
    k = plant.k
    if plant.senses_at(k):  # every step; in drive mode every command period
        mark("sense_start", k)
        plant.publish_sensing()
        mark("sense_end", k)
        answered(k)
    else:  # drive mode within a period: the drives run on the commands in force
        plant.publish_sensing(to_agents=False)
        received()
    if plant.commands_due_at(k):
        await_commands(k)
        mark("cmds_in", k)
    plant.bus.advance_to_step(k)
    plant.integrate()
    mark("step_end", k)
    return k
