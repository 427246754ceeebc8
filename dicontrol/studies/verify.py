"""Points run again over real processes and compared, bit for bit, with their run in one process.

A lockstep point runs in one process on the in-memory bus; the suite proves that run equal to the
distributed one for free runs, and an experiment's client paces the arm in simulated time
(dicontrol/launch/client.py), so an experiment gives the same numbers either way. ``--verify-distributed K``
checks it on the study's own points: K of them, drawn at random with a seed taken from the study's points
(the same K on a rerun, whose distributed results are then read back), run again as real processes on a
Zenoh router on loopback. Any metric that differs in one bit fails the check.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

from dicontrol.cluster.draw import draw
from dicontrol.studies.point_run import PointResult, PointTask

# Experiments whose lockstep points can run over real processes as in one process (the delay-margin sweep runs in
# process only; a real-time point runs over processes anyway).
VERIFIABLE = ("step-response", "static-stiffness", "contact")


@dataclass(frozen=True)
class Check:
    """One point run both ways.

    Attributes:
        key: The point's key.
        label: The point as the table names it (StudyPoint.label).
        in_process: Its metrics run in one process (SI units or fractions).
        distributed: The same metrics over real processes; empty where that run failed.
        error: Why the distributed run did not finish, or None.
    """

    key: str
    label: str
    in_process: dict[str, float | None]
    distributed: dict[str, float | None]
    error: str | None

    @property
    def equal(self) -> bool:
        """Every metric the same float, bit for bit (None where both have none)."""
        return self.error is None and self.in_process == self.distributed


@dataclass(frozen=True)
class Verification:
    """The points drawn and what their distributed runs gave.

    Attributes:
        asked: How many points were asked for (--verify-distributed K).
        seed: The seed of the draw.
        checks: The points drawn, each run both ways.
        note: Why fewer were drawn than asked, or "".
    """

    asked: int
    seed: int
    checks: tuple[Check, ...]
    note: str = ""

    @property
    def passed(self) -> bool:
        return all(c.equal for c in self.checks)

    def summary(self) -> str:
        if not self.checks:
            return f"verify-distributed: no point checked{': ' + self.note if self.note else ''}"
        same = sum(c.equal for c in self.checks)
        lines = [
            f"verify-distributed: {same} of {len(self.checks)} points drawn at random (seed {self.seed}) "
            "gave the same metrics, bit for bit, over real processes" + (f"; {self.note}" if self.note else "")
        ]
        for c in self.checks:
            if not c.equal:
                lines.append(
                    f"  DIFFERS {c.label}: in one process {c.in_process}, over processes "
                    + (c.distributed and str(c.distributed) or f"failed: {c.error}")
                )
        return "\n".join(lines)

    def to_dict(self) -> dict:
        return {
            "asked": self.asked,
            "seed": self.seed,
            "note": self.note,
            "passed": self.passed,
            "checks": [{**asdict(c), "equal": c.equal} for c in self.checks],
        }


def verify(
    experiment: str,
    results: Sequence[PointResult],
    labels: dict[str, str],
    argvs: dict[str, tuple[str, ...]],
    k: int,
    folder: Path,
    run: Callable[[list[PointTask], Callable[[PointResult], None]], object],
    code_version: str,
) -> Verification:
    """Draw ``k`` of the finished ``results`` and run them again over real processes with ``run`` (the study's
    engine: it calls back with each result); their results are kept in ``folder/KEY.json`` and read back on a
    rerun. Returns what each gave."""
    if experiment not in VERIFIABLE:
        why = (
            "its points ran over real processes already"
            if experiment == "realtime-hold"
            else f"{experiment} points run in process only"
        )
        return Verification(k, 0, (), why)
    finished = {r.key: r for r in results if r.error is None and r.key in argvs}
    chosen, seed = draw(list(finished), k)
    note = f"only {len(finished)} points finished" if len(chosen) < k else ""
    done: dict[str, PointResult] = {}
    for key in chosen:
        try:
            done[key] = PointResult.from_dict(json.loads((folder / f"{key}.json").read_text()))
        except (OSError, ValueError, TypeError):
            pass
    todo = [PointTask(key, experiment, argvs[key], code_version, distributed=True) for key in chosen if key not in done]

    def keep(result: PointResult) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{result.key}.json").write_text(result.to_json())
        done[result.key] = result

    if todo:
        run(todo, keep)
    checks = []
    for key in chosen:
        again = done.get(key)
        error = "it did not run" if again is None else again.error
        checks.append(
            Check(key, labels[key], finished[key].metrics, {} if again is None or again.error else again.metrics, error)
        )
    return Verification(k, seed, tuple(checks), note)
