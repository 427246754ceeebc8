"""`dic report --verify-distributed K`: K of the report's lockstep experiments, drawn at random, run again over
real processes and compared with their in-process run, field by field, bit for bit.

The fields compared are every result the experiment measured in simulation; left out are those of the wall
clock and of the processes (``wall_s``, exit codes) and the plant's counts read when the run stops (how far
the plant has run when its statistics are asked depends on the transport, not on the experiment).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from dicontrol.cluster.draw import draw

# Fields not compared, wherever they are in a result: the wall clock's, the processes', the stop's counts.
NOT_COMPARED = frozenset(
    {
        "wall_s",
        "exit_codes",
        "command_periods",
        "late_commands",
        "late_share",
        "part_stats_links",
        "safe_stop_at_wall_s",
    }
)
# The experiments that run over real processes as they run in one process (the splits' lockstep part measures
# the wall clock's speed; the delay-margin sweep is dozens of runs: left to the studies' verification).
VERIFIABLE = ("run_step_response", "run_static_stiffness", "run_large_displacement", "run_path", "run_contact")


@dataclass(frozen=True)
class StepCheck:
    """One report experiment run both ways.

    Attributes:
        arm: The arm's section.
        key: The experiment's key in the report (``step``, ``static`` ...).
        title: As the progress lines name it.
        differs: The fields whose values differ ("/decoupler/estimate_error_n[0]"), empty if none.
        error: Why the run over real processes did not finish, or None.
    """

    arm: str
    key: str
    title: str
    differs: tuple[str, ...]
    error: str | None

    @property
    def equal(self) -> bool:
        return self.error is None and not self.differs


@dataclass(frozen=True)
class ReportVerification:
    """What ``--verify-distributed K`` drew and found (seed: of the draw, from the experiments' keys)."""

    asked: int
    seed: int
    checks: tuple[StepCheck, ...]

    @property
    def passed(self) -> bool:
        return all(c.equal for c in self.checks)

    def summary(self) -> str:
        same = sum(c.equal for c in self.checks)
        lines = [
            f"verify-distributed: {same} of {len(self.checks)} experiments drawn at random (seed {self.seed}) "
            "gave the same results, bit for bit, over real processes"
        ]
        for c in self.checks:
            if not c.equal:
                lines.append(f"  DIFFERS {c.arm} {c.title}: " + (c.error or ", ".join(c.differs[:8])))
        return "\n".join(lines)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ReportVerification:
        """As ``to_dict`` wrote it (a report's run.json, ``verification``)."""
        checks = tuple(
            StepCheck(c["arm"], c["key"], c["title"], tuple(c["differs"]), c["error"]) for c in data["checks"]
        )
        return cls(int(data["asked"]), int(data["seed"]), checks)

    def to_dict(self) -> dict[str, Any]:
        return {
            "asked": self.asked,
            "seed": self.seed,
            "passed": self.passed,
            "checks": [
                {
                    "arm": c.arm,
                    "key": c.key,
                    "title": c.title,
                    "equal": c.equal,
                    "differs": list(c.differs),
                    "error": c.error,
                }
                for c in self.checks
            ],
        }


def _leaves(value: Any, path: str = "") -> Iterator[tuple[str, Any]]:
    if isinstance(value, dict):
        for k, v in value.items():
            if k not in NOT_COMPARED:
                yield from _leaves(v, f"{path}/{k}")
    elif isinstance(value, list | tuple):
        for i, v in enumerate(value):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, value


def differing(a: dict[str, Any], b: dict[str, Any]) -> tuple[str, ...]:
    """The paths of the compared fields whose values are not the same (a field only one has included)."""
    la, lb = dict(_leaves(a)), dict(_leaves(b))
    missing = object()
    return tuple(sorted(p for p in la.keys() | lb.keys() if la.get(p, missing) != lb.get(p, missing)))


def draw_steps(candidates: list[tuple[str, str]], k: int) -> tuple[list[tuple[str, str]], int]:
    """``k`` of the (arm, key) candidates at random; the seed comes from them, so a rerun draws the same."""
    labels = {f"{arm}/{key}": (arm, key) for arm, key in candidates}
    chosen, seed = draw(list(labels), k)
    return [labels[c] for c in chosen], seed
