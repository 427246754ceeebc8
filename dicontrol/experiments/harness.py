"""What every experiment does around its measurement: launch, watch, wait for rest, stop."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from coupler.task_space import TaskSpace
from dicontrol.bus.zenoh_bus import BusOptions
from dicontrol.common.errors import DicError
from dicontrol.config.system_config import SystemConfig
from dicontrol.experiments.settle import is_settled
from dicontrol.launch.client import SystemClient
from dicontrol.launch.launcher import System, free_tcp_endpoint, launch
from dicontrol.model.arm_model import ArmModel
from dicontrol.model.robots import get_robot
from dicontrol.protocol.part_stats import PartStats, PlantStats, plain


def progress(text: str) -> None:
    """Progress goes to stderr, so stdout keeps only the results."""
    print(text, file=sys.stderr, flush=True)


def run_task_space(cfg: SystemConfig) -> TaskSpace:
    """The robot's task coordinates with rotations measured from the orientation at cfg.q0.

    The experiments' displacements are differences of these values; with the
    reference at the run's own equilibrium the rotations stay at the size of the
    displacement (mrad), where the difference of rotation vectors is the
    geodesic log(R_a R_b^T) to second order, whatever q0 the user chose.
    """
    model = ArmModel(get_robot(cfg.robot))
    return replace(model.task_space, R_ref=model.ee_rotation(np.array(cfg.q0, dtype=float)))


SETTLE_CHECK_S = 0.02  # how often, in simulated time, a wait for rest looks at the poses [s]


class Run:
    """Drives one experiment through a SystemClient; all times in simulation seconds."""

    def __init__(
        self, client: SystemClient, cfg: SystemConfig, check: Callable[[], None], timeout_s: float = 30.0
    ) -> None:
        self.client, self.cfg = client, cfg
        self.task_space = run_task_space(cfg)
        self.task = self.task_space.names
        self.check = check  # raises if a part of the system has exited
        self.timeout_s = timeout_s

    def wait_pair(self, min_k: int) -> Any:
        """The newest (PlantState, EePose) pair once it is at step >= min_k; a part that exits meanwhile raises."""
        return self.client.wait_pair(min_k, self.timeout_s, self.check)

    def pose_of(self, pair: Any) -> np.ndarray:
        """Task coordinates of a (PlantState, EePose) pair, shape (m,)."""
        return self.task_space.values_from_quat(np.array(pair[1].pos), np.array(pair[1].quat), np.array(pair[0].q))

    def settle(
        self, reference: np.ndarray, scale: float, rel_tol: float, min_s: float = 0.4, max_s: float = 10.0
    ) -> tuple[np.ndarray, float, bool]:
        """Wait for rest; return the mean pose over the last 0.1 s, the time taken and whether it settled.

        Rest is checked once every SETTLE_CHECK_S of simulated time (not of the wall clock), on the poses
        of every step since the wait began, each computed once.
        """
        start = self.wait_pair(0)[0].k
        last = start
        dt = self.cfg.dt
        every = max(1, round(SETTLE_CHECK_S / dt))
        times: list[float] = []
        poses: list[np.ndarray] = []
        seen = start - 1
        while True:
            self.check()
            latest = self.wait_pair(last + every)[0]
            last = latest.k
            elapsed = (latest.k - start) * dt
            for pair in self.client.pairs_since(seen + 1):
                if pair[0].k > seen:
                    times.append(pair[0].t)
                    poses.append(self.pose_of(pair))
                    seen = pair[0].k
            t, x = np.array(times), np.array(poses)
            if elapsed >= min_s and is_settled(t, x, reference, scale, 0.3, rel_tol):
                return x[t >= t[-1] - 0.1].mean(axis=0), elapsed, True
            if elapsed > max_s:
                return x[t >= t[-1] - 0.1].mean(axis=0), elapsed, False


@dataclass
class Harness:
    """A launched system and a client watching it; ``exit_codes`` is filled once it is stopped."""

    cfg: SystemConfig
    system: System | None  # None: attached to an arm that was already running (``--connect``)
    client: SystemClient
    run: Run
    log_path: Path
    exit_codes: dict[str, int] = field(default_factory=dict)
    part_stats: dict[str, PartStats] = field(default_factory=dict)  # every part's, just before the stop

    @property
    def plant_stats(self) -> PlantStats | None:
        """The plant's statistics just before the stop (None if it did not answer)."""
        plant = self.part_stats.get("plant")
        return plant if isinstance(plant, PlantStats) else None

    def stats_summary(self) -> dict[str, Any]:
        """Late commands, and what each part's impaired links did, from ``part_stats`` (results.json's fields)."""
        plant = self.plant_stats
        return {
            "late_commands": None if plant is None else list(plant.late_commands),
            "command_periods": None if plant is None else list(plant.command_periods),
            "late_share": None if plant is None else plant.late_share,
            "safe_stop": None if plant is None else plain(plant.safe_stop),
            "part_stats_links": {p: plain(s.links) for p, s in self.part_stats.items() if s.links},
        }


# Where a lockstep experiment runs when its caller does not say: over real processes (the default), or in
# this process (``in_process_runs``: `dic report`'s workers set it for every experiment they run).
_IN_PROCESS: ContextVar[bool] = ContextVar("dic_experiments_in_process", default=False)


@contextmanager
def in_process_runs() -> Iterator[None]:
    """Within it, every lockstep experiment launched without ``attach`` runs in this process (``launched``)."""
    token = _IN_PROCESS.set(True)
    try:
        yield
    finally:
        _IN_PROCESS.reset(token)


@contextmanager
def launched(
    cfg: SystemConfig,
    out_dir: Path,
    title: str,
    attach: BusOptions | None = None,
    in_process: bool | None = None,
    paced: bool = True,
    secure: Path | None = None,
) -> Iterator[Harness]:
    """Launch the distributed system for ``cfg`` on a free port, wait until every agent answers.

    The system log goes to ``out_dir/system.log``; any part exiting during the
    experiment stops it with an error naming the part. Everything is stopped on
    the way out, whatever happened.

    With ``attach`` the experiment runs on the arm already running there instead (its configuration
    must be ``cfg``: see ``dicontrol.launch.client.running_config``, the configuration it was started
    with; a `dic set` made since is not seen); nothing is launched or stopped, a part whose token vanishes stops the
    experiment, and the decoupler setting and the wrench are put back as they were at the end.

    With ``in_process`` the same parts run in this process on the in-memory bus (lockstep only), the
    client stepping them as it waits (dicontrol.launch.in_process): the run's trajectory is then fixed
    in simulated time alone, whatever the machine's load. Without it (None), as ``in_process_runs`` says, for
    lockstep runs.

    ``paced`` (lockstep): the experiment's client fixes what it does to the arm in simulated time and, over real
    processes, holds the plant at the step it last waited for (dicontrol/launch/client.py): the arm then moves
    only as the experiment waits. ``paced=False`` for a harness whose arm others drive meanwhile (`dic set` from
    another process): its waits see the newest state, and its pushes apply when they arrive.

    ``secure``: the system launched with that secure profile (``dic certs``), the experiment's client connecting
    as the arm's operator (it pushes, asks `dic set` and holds the lockstep plant). Real processes only.
    """
    if in_process is None:
        in_process = _IN_PROCESS.get() and attach is None and secure is None and cfg.mode == "lockstep"
    if in_process:
        with _in_process(cfg, title) as in_process_run:
            yield in_process_run
        return
    out_dir.mkdir(parents=True, exist_ok=True)
    if attach is not None:
        with _attached(cfg, attach, title) as on_running:
            yield on_running
        return
    endpoint = free_tcp_endpoint()
    log_path = out_dir / "system.log"
    log_path.write_bytes(b"")
    progress(f"{title}: launching router, orchestrator, plant and {len(cfg.q0)} agents on {endpoint} (log: {log_path})")
    system = launch(cfg, endpoint, log_path=log_path, secure=secure)
    harness: Harness | None = None
    client_config = None
    if secure is not None:
        from dicontrol.security.profile import config_file

        client_config = config_file(secure, cfg.arm, "operator")
    try:
        with SystemClient(
            BusOptions(connect=(system.endpoint,), config_file=client_config),
            cfg.arm,
            len(cfg.q0),
            cfg=cfg,
            paced=paced and cfg.mode == "lockstep",
        ) as client:

            def check() -> None:
                exited = system.exited()
                if exited:
                    raise DicError(f"parts of the system exited during the experiment: {exited}; see {log_path}")

            harness = Harness(cfg, system, client, Run(client, cfg, check), log_path)
            client.wait_pair(50, 60.0, check)  # every agent is up and answering
            yield harness
            harness.part_stats = client.all_stats()
    finally:
        codes = system.stop()
        if harness is not None:
            harness.exit_codes.update(codes)


@contextmanager
def _in_process(cfg: SystemConfig, title: str) -> Iterator[Harness]:
    from dicontrol.launch.in_process import InProcessSystem

    progress(f"{title}: in this process, on the in-memory bus")
    system = InProcessSystem(cfg)
    with SystemClient(
        system.network.bus("client"), cfg.arm, len(cfg.q0), cfg=cfg, step=system.step, paced=True
    ) as client:
        harness = Harness(cfg, None, client, Run(client, cfg, lambda: None), Path("-"))
        client.wait_pair(50, 60.0)
        yield harness
        harness.part_stats = client.all_stats()


@contextmanager
def _attached(cfg: SystemConfig, opts: BusOptions, title: str) -> Iterator[Harness]:
    from dicontrol.protocol.keys import Keys

    keys = Keys(cfg.arm)
    parts = {keys.alive(p) for p in ["plant", "orchestrator", *[f"agent{i}" for i in range(len(cfg.q0))]]}
    progress(f"{title}: on the arm running at {list(opts.connect)}")
    from dicontrol.launch.client import running_config

    # The client paces the arm as it runs (its state rate, its impairments), not as the experiment would have
    # launched it: a state period it does not publish would leave the client's limit short of the next state.
    running = running_config(opts, cfg.arm, "experiment")
    with SystemClient(opts, cfg.arm, len(cfg.q0), cfg=running, paced=running.mode == "lockstep") as client:

        def check() -> None:
            missing = parts - client.bus.alive(keys.alive("*"))
            if missing:
                raise DicError(f"parts of the running arm are gone during the experiment: {sorted(missing)}")

        check()
        harness = Harness(cfg, None, client, Run(client, cfg, check), Path("-"))
        before = client.wait_pair(0, 30.0, check)[0]
        client.wait_pair(before.k + 50, 60.0, check)
        decoupler = client.agent_stats(0).decoupler  # as the arm has it now (a dic set may have changed it)
        try:
            yield harness
            harness.part_stats = client.all_stats()
        finally:
            try:  # put back what the experiment changes: the wrench, and the decoupler (static-stiffness switches it)
                w = list(before.wrench)
                client.set_wrench(w[:3], w[3:])
                if isinstance(decoupler, bool):
                    client.set(decoupler=decoupler)
            except DicError as exc:  # the arm lost a part: say so, but keep the experiment's own error
                progress(f"could not put the running arm back as it was: {exc}")
