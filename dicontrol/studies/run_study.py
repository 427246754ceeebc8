"""`dic study FILE.yaml`: check every point, run the missing ones, write the table and the page."""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from dicontrol.cluster.code_version import code_version, commit
from dicontrol.config.pd_loop_choice import usable_cores
from dicontrol.studies.point_run import PointResult, PointTask, run_point
from dicontrol.studies.run_points import Progress, run_tasks
from dicontrol.studies.store import PointStore
from dicontrol.studies.study_file import Study, load_study
from dicontrol.studies.verify import Verification, verify


@dataclass(frozen=True)
class StudyOutcome:
    """What a study run leaves: every point's result (None where it has not run), and the files written.

    Attributes:
        ran: Points run this time.
        reused: Points found in the folder from an earlier run.
        interrupted: Whether Ctrl-C stopped it before every point ran.
    """

    study: Study
    results: tuple[PointResult | None, ...]
    ran: int
    reused: int
    interrupted: bool
    table: Path
    page: Path
    verification: Verification | None = None

    @property
    def failed(self) -> int:
        return sum(1 for r in self.results if r is not None and r.error is not None)

    def summary(self) -> str:
        done = sum(r is not None for r in self.results)
        missing = len(self.results) - done
        parts = [f"{done} of {len(self.results)} points ({self.ran} run now, {self.reused} from earlier runs)"]
        if self.failed:
            parts.append(f"{self.failed} did not finish (their error is in the table)")
        if missing:
            parts.append(f"{missing} missing: run the same command again to run only them")
        text = f"study {self.study.path}: " + "; ".join(parts) + f"\n  table: {self.table}\n  page:  {self.page}"
        return text if self.verification is None else text + "\n" + self.verification.summary()

    @property
    def passed(self) -> bool:
        """No verified point differed (a point that went unstable or failed is a row, not a failed study)."""
        return self.verification is None or self.verification.passed


def run_study(
    path: Path,
    out: Path,
    jobs: int | None = None,
    cluster: str | None = None,
    distributed: bool = False,
    verify_distributed: int = 0,
) -> StudyOutcome:
    """Run the study of ``path`` into ``out``: only its points not already stored there; then, unless every
    point ran over real processes already, ``verify_distributed`` of them again that way (dicontrol/studies/
    verify.py), kept in ``out/verified/``."""
    from dicontrol.studies.study_report import write_page, write_table

    study = load_study(path)
    store = PointStore(out)
    results: dict[str, PointResult] = {}
    for point in study.points:
        found = store.load(point.key)
        if found is not None and found.error is None:
            results[point.key] = found
    reused = len({p.key for p in study.points if p.key in results})
    missing: dict[str, PointTask] = {}
    realtime = {p.key for p in study.points if p.realtime}
    for point in study.points:
        if point.key not in results and point.key not in missing:
            missing[point.key] = PointTask(
                point.key, study.experiment, point.argv, code_version(), distributed or point.realtime
            )
    unique = len({p.key for p in study.points})
    print(
        f"study: {len(study.points)} points ({unique} distinct), {reused} already in {store.folder}, "
        f"{len(missing)} to run",
        file=sys.stderr,
    )
    progress = Progress(unique, reused)
    ran = 0

    def keep(result: PointResult) -> None:
        nonlocal ran
        store.save(result)
        results[result.key] = result
        ran += 1

    interrupted = False
    verification: Verification | None = None
    started = time.monotonic()
    try:
        run_tasks(
            [t for t in missing.values() if t.key not in realtime],
            study.robot,
            keep,
            jobs=jobs,
            cluster=cluster,
            progress=progress,
        )
        for task in (t for t in missing.values() if t.key in realtime):  # alone, on every core this process has
            result = run_point(task)
            keep(result)
            progress.advance(result)
        if missing:
            progress.show(final=True)
        if verify_distributed > 0 and not distributed:
            verification = _verify(study, results, verify_distributed, out, jobs, cluster)
    except KeyboardInterrupt:
        interrupted = True
        print("\nstudy: stopped; every finished point is kept", file=sys.stderr)
    finally:
        out.mkdir(parents=True, exist_ok=True)
        rows = tuple(results.get(p.key) for p in study.points)
        table = write_table(study, rows, out / "results.csv")
        page = write_page(study, rows, out, verification)
        if missing and not interrupted:  # how the points were made, for the pages that quote the study
            (out / "run.json").write_text(
                json.dumps(
                    {
                        "commit": commit(),
                        "code_version": code_version(),
                        "wall_s": time.monotonic() - started,
                        "workers": None if cluster else min(jobs or usable_cores(), len(set(missing) - realtime)),
                        "cluster": cluster,
                        "ran": ran,
                        "reused": reused,
                        "realtime_points": {
                            "ran": sum(k in realtime for k in missing),
                            "one_at_a_time": True,
                            "cores_each": usable_cores(),
                        },
                    },
                    indent=2,
                )
            )
        if verification is not None:
            (out / "verification.json").write_text(json.dumps(verification.to_dict(), indent=2))
    return StudyOutcome(study, rows, ran, reused, interrupted, table, page, verification)


def _verify(
    study: Study, results: dict[str, PointResult], k: int, out: Path, jobs: int | None, cluster: str | None
) -> Verification:
    """``k`` finished points run again over real processes on the same engine, compared bit for bit."""
    labels = {p.key: p.label() for p in study.points}
    argvs = {p.key: p.argv for p in study.points if not p.realtime}  # real-time points ran over processes
    finished = [results[key] for key in dict.fromkeys(p.key for p in study.points) if key in results]

    def run(tasks: list[PointTask], keep: object) -> None:
        print(
            f"study: {len(tasks)} point{'' if len(tasks) == 1 else 's'} again over real processes, to compare",
            file=sys.stderr,
        )
        progress = Progress(len(tasks), 0, label="verify")
        run_tasks(tasks, study.robot, keep, jobs=jobs, cluster=cluster, progress=progress)  # type: ignore[arg-type]
        progress.show(final=True)

    return verify(study.experiment, finished, labels, argvs, k, out / "verified", run, code_version())
