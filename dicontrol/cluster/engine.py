"""Work on Dask distributed: a local cluster on this machine's cores, or one already up.

Dask, not a scheduler of our own: its scheduler and workers start as plain commands on any host
(``dask scheduler``, ``dask worker ADDRESS``), on Kubernetes with its own operator or Helm chart, and
a local cluster in a second (docs/studies.md; docs/design.md says why Dask rather than Ray). Each worker
runs one item at a time (one thread: a point or an experiment is a single-threaded simulation), in its
own process.

Before its first item every worker is asked which code it runs (code_version) and whether it reads the
arms of the work alike: a worker that differs is refused, with the reason, and given nothing.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from dicontrol.cluster.code_version import code_version
from dicontrol.common.errors import DicError
from dicontrol.config.pd_loop_choice import usable_cores


def worker_fingerprint(robot: str) -> dict[str, str]:
    """What a worker runs: its code version and the sha256 of the study's arm model as it reads it."""
    from dicontrol.model.mujoco_model import model_sha256
    from dicontrol.model.robots import get_robot

    try:
        arm = model_sha256(get_robot(robot))
    except DicError as exc:
        arm = f"cannot read the arm: {exc}"
    return {"code": code_version(), "arm": arm}


@dataclass(frozen=True)
class Workers:
    """The cluster's workers: those that may run points, and those refused with the reason."""

    accepted: tuple[str, ...]
    refused: dict[str, str]


def check_workers(client: Any, robot: str) -> Workers:
    """Ask every worker for its fingerprint; accept those equal to this process's."""
    here = worker_fingerprint(robot)
    theirs = client.run(worker_fingerprint, robot)
    accepted, refused = [], {}
    for address, fp in sorted(theirs.items()):
        if fp["code"] != here["code"]:
            refused[address] = f"it runs code {fp['code']}, this study's is {here['code']}"
        elif fp["arm"] != here["arm"]:
            refused[address] = f"its arm {robot} is not this study's ({fp['arm'][:60]} against {here['arm'][:16]})"
        else:
            accepted.append(address)
    return Workers(tuple(accepted), refused)


# A local cluster's workers run the points as plain processes would. Dask's nanny starts each worker with
# MALLOC_TRIM_THRESHOLD_=65536, which made glibc hand memory back to the kernel at every turn of a point's
# many small allocations: a point took 1.1 s in a worker against 0.8 s in a plain process (0.15 s of it in
# the kernel); without it, 0.84 s. The statistical profiler (a thread sampling every stack each 10 ms) is
# off, and the memory and system monitors look less often than the defaults (100 and 500 ms).
LOCAL_CLUSTER_CONFIG = {
    "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1, "OPENBLAS_NUM_THREADS": 1},
    "distributed.worker.profile.enabled": False,
    "distributed.worker.memory.monitor-interval": "2s",
    "distributed.admin.system-monitor.interval": "2s",
}


def run_on_cluster(
    fn: Callable[[Any], Any],
    items: list[Any],
    robots: list[str],
    on_result: Callable[[Any, Any], None],
    jobs: int | None = None,
    cluster: str | None = None,
    names: list[str] | None = None,
    priorities: list[int] | None = None,
) -> Workers:
    """``fn(item)`` for every item on a Dask cluster, ``on_result(item, result)`` in this thread as each finishes.

    ``cluster``: the scheduler's address (``tcp://HOST:PORT``); without it a local cluster of ``jobs`` worker
    processes (default: the usable cores) is started and stopped here. Only workers that run this code and
    read every arm of ``robots`` alike get work. Ctrl-C cancels what has not finished and stops the local
    cluster's workers (what they run ends with them); what finished is kept. ``fn`` must not raise for an
    item's own failure: an exception here ends the whole run. ``priorities``: higher first (the longest
    work first, so that no long item starts last and runs alone).
    """
    import dask
    from distributed import Client, LocalCluster, as_completed

    if not items:
        return Workers((), {})
    local = None
    quiet = logging.getLogger("distributed")
    level = quiet.level
    quiet.setLevel(logging.ERROR)
    try:
        if cluster is None:
            n = min(jobs or usable_cores(), len(items))
            with dask.config.set(LOCAL_CLUSTER_CONFIG):
                local = LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    dashboard_address=None,
                    silence_logs=logging.ERROR,
                    host="127.0.0.1",
                )
            client = Client(local)
        else:
            try:
                client = Client(cluster, timeout=10)
            except (OSError, TimeoutError) as exc:
                raise DicError(
                    f"no Dask scheduler answers at {cluster}: {exc} (start one with `dask scheduler`, "
                    "see docs/studies.md)"
                ) from None
        try:
            workers = Workers(tuple(client.scheduler_info()["workers"]), {})
            for robot in robots:
                checked = check_workers(client, robot)
                workers = Workers(
                    tuple(w for w in workers.accepted if w in checked.accepted), {**workers.refused, **checked.refused}
                )
            for address, why in workers.refused.items():
                print(f"dic: worker {address} refused: {why}", file=sys.stderr)
            if not workers.accepted:
                raise DicError(f"no worker of the cluster can run this ({len(workers.refused)} refused)")
            # In priority order: a worker takes the first item submitted at once, before the others are known.
            order = sorted(range(len(items)), key=lambda i: -(0 if priorities is None else priorities[i]))
            futures = {
                client.submit(
                    fn,
                    items[i],
                    key=None if names is None else names[i],
                    pure=False,
                    workers=list(workers.accepted),
                    allow_other_workers=False,
                    priority=0 if priorities is None else priorities[i],
                ): items[i]
                for i in order
            }
            try:
                for future in as_completed(futures):
                    on_result(futures[future], future.result())
            except BaseException:
                client.cancel(list(futures), force=True)
                raise
            return workers
        finally:
            client.close()
    finally:
        if local is not None:
            local.close(timeout=10)
        quiet.setLevel(level)
