"""The supervisor's rule for starting a dead part again: a part that refused to start (exit 2) is not started again,
one that crashed is, up to MAX_RESTARTS times."""

import signal

import dicontrol.launch.supervisor as supervisor
from dicontrol.launch.supervisor import MAX_RESTARTS, supervise


class FakeSystem:
    """exited() reports ``codes`` for ``name`` once per call until restarts run out; restart() counts."""

    def __init__(self, name: str, code: int) -> None:
        self.name, self.code, self.restarts = name, code, 0

    def exited(self) -> dict[str, int]:
        return {self.name: self.code}

    def restart(self, name: str) -> None:
        self.restarts += 1


def test_a_refused_part_is_not_started_again_and_a_crashed_one_is(monkeypatch):
    """Exit 2 (refused: a second orchestrator on an arm): no restart, and its death is recorded; a SIGKILLed
    orchestrator: started again MAX_RESTARTS times, then given up."""
    monkeypatch.setattr(supervisor, "POLL_S", 0.0)
    refused = FakeSystem("orchestrator", 2)
    run = supervise(refused, restart=True)
    assert refused.restarts == 0 and run.restarts == {} and len(run.deaths) == 1
    killed = FakeSystem("orchestrator", -signal.SIGKILL)
    run = supervise(killed, restart=True)
    assert killed.restarts == MAX_RESTARTS == run.restarts["orchestrator"]
