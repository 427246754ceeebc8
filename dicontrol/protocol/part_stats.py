"""A part's statistics, typed: what `stats/<part>` answers and `stats/<part>/final` carries (docs/wire.md).

Each part's statistics are one frozen dataclass: ``PlantStats``, ``AgentStats``, ``OrchestratorStats``. The
part builds it and sends ``encode_stats(stats)``, a msgpack map whose keys are the field names; a reader
decodes with ``decode_stats(part, payload)`` (or ``stats_from_map`` for a map already read, as a
``--stats-json`` file holds it), which checks every field against its type and raises WireError naming
the first field that is wrong. What a driver adds beside the fields (its scheduling, its resends) is
kept, unchecked, in ``extra``.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache
from typing import Any, ClassVar, TypeVar, Union, cast

from dicontrol.common.errors import WireError
from dicontrol.protocol.wire import _pack, _unpack


@dataclass(frozen=True)
class LinkCounts:
    """What one impaired link did (the impairment layer's counters)."""

    sent: int
    delivered: int
    dropped: int
    duplicated: int
    late: int


@dataclass(frozen=True)
class SafeStop:
    """The plant's safe stop: the first joint beyond its velocity limit [rad/s], at ``step``."""

    step: int
    joint: int
    velocity_rad_s: float
    limit_rad_s: float


@dataclass(frozen=True)
class LostBrake:
    """Why the plant's brakes hold the arm: a joint's commands were lost (``reason``), since ``step``."""

    reason: str
    step: int
    joints: tuple[int, ...]


@dataclass(frozen=True)
class Percentiles:
    """The median, the 99th percentile and the largest of a loop's recent iterations [us] (None before any)."""

    p50: float | None
    p99: float | None
    max: float | None


@dataclass(frozen=True)
class LoopTiming:
    """A part's loop timing as ros2_control and libfranka report it (dicontrol/runtime/loop_stats.py).

    Attributes:
        iterations: Loop iterations so far; deadline_misses: those that started more than 1.5 periods after the
            one before.
        period_us, jitter_us, compute_us: Over the last ``window`` iterations: the period, its distance from the
            nominal period, and the compute time of each [us].
        max_period_us_run, max_compute_us_run: The largest period and compute time over the whole run [us].
        nominal_period_us: The nominal period [us] (None: an event-driven loop).
    """

    iterations: int
    period_us: Percentiles
    jitter_us: Percentiles
    compute_us: Percentiles
    deadline_misses: int
    window: int
    max_period_us_run: float | None
    max_compute_us_run: float | None
    nominal_period_us: float | None


# --- events: what a part kept of what happened to it, each a map on the wire tagged by ``event`` ----------------


class _Event:
    """What every event has: its tag, ``event``, one of its type's ``KINDS``."""

    KINDS: ClassVar[tuple[str, ...]] = ()
    event: str

    def __post_init__(self) -> None:
        if self.event not in self.KINDS:
            raise ValueError(f"{type(self).__name__}.event must be one of {list(self.KINDS)}, not {self.event!r}")


@dataclass(frozen=True)
class PeerTokenEvent(_Event):
    """An agent saw a peer agent's liveliness token vanish (``alive`` false) or appear, at ``monotonic_s`` [s]
    (the time its process heard of it)."""

    peer: int
    alive: bool
    monotonic_s: float
    event: str = "peer_token"
    KINDS: ClassVar[tuple[str, ...]] = ("peer_token",)


@dataclass(frozen=True)
class PartTokenEvent(_Event):
    """An agent saw the plant's (``plant_token``) or the orchestrator's (``orchestrator_token``) liveliness token
    vanish or appear, at ``monotonic_s`` [s]."""

    event: str
    alive: bool
    monotonic_s: float
    KINDS: ClassVar[tuple[str, ...]] = ("plant_token", "orchestrator_token")


@dataclass(frozen=True)
class PeerTermsEvent(_Event):
    """An agent dropped (``dropped``) a peer's decoupler terms at ``step``, or took them back (``restored``);
    ``reason`` is why they were dropped ("token", "stale", "unseen"), ``monotonic_s`` [s] when."""

    event: str
    peer: int
    step: int
    reason: str
    monotonic_s: float
    KINDS: ClassVar[tuple[str, ...]] = ("dropped", "restored")


@dataclass(frozen=True)
class AgentTokenEvent(_Event):
    """The plant saw joint ``joint``'s agent token vanish or appear, at its step ``step`` and ``monotonic_s`` [s]."""

    joint: int
    alive: bool
    step: int
    monotonic_s: float
    event: str = "agent_token"
    KINDS: ClassVar[tuple[str, ...]] = ("agent_token",)


@dataclass(frozen=True)
class BrakeEvent(_Event):
    """The plant put every brake on at ``step``: ``reason`` ("start", "resumed", "lost command"), for
    ``joints``; ``monotonic_s`` [s] when."""

    reason: str
    step: int
    joints: tuple[int, ...]
    monotonic_s: float
    event: str = "brake"
    KINDS: ClassVar[tuple[str, ...]] = ("brake",)


@dataclass(frozen=True)
class ReleaseEvent(_Event):
    """The plant released its brakes at ``step``, after holding them ``held_steps``; ``monotonic_s`` [s] when."""

    step: int
    held_steps: int
    monotonic_s: float
    event: str = "release"
    KINDS: ClassVar[tuple[str, ...]] = ("release",)


AgentEvent = PeerTokenEvent | PartTokenEvent | PeerTermsEvent
PlantEvent = AgentTokenEvent | BrakeEvent | ReleaseEvent
EVENT_TYPES: tuple[type, ...] = (
    PeerTokenEvent,
    PartTokenEvent,
    PeerTermsEvent,
    AgentTokenEvent,
    BrakeEvent,
    ReleaseEvent,
)


def late_share_of(late_commands: Sequence[int] | None, command_periods: Sequence[int] | None) -> float | None:
    """The share of command periods integrated with a held command, over every joint: sum(late) / sum(periods).

    Args:
        late_commands: Per joint, the command periods integrated with a held command (None: not counted).
        command_periods: Per joint, the command periods so far.

    Returns None when either is missing or empty.
    """
    if not late_commands or not command_periods:
        return None
    return sum(late_commands) / max(1, sum(command_periods))


@dataclass(frozen=True)
class PlantStats:
    """The plant's statistics.

    Attributes:
        part: "plant".
        rejected: Refused messages by key; last_reason: the newest reason by key.
        k, steps: The newest integrated step.
        late_commands, longest_late_streak, command_periods: Per joint: the command periods integrated with a
            held command, the longest run of them, and the command periods so far.
        pd_loop: Where the PD loops run ("agent" or "drive").
        safe_stop: The safe stop, if one was made.
        lost_brake: Why the brakes hold the arm now, if they do.
        braked_steps: Steps integrated with the brakes on.
        events: The newest brakes, releases and agent tokens seen, oldest first.
        cmd_timeout_steps: The command timeout [steps].
        command_success_rate: Per joint, the share of recent command periods on time (None before any).
        wrench: The wrench applied at the tip, force [N] then torque [N m].
        links: What each impaired link did, by link.
        late_pushes: Pushes that came after the step they named.
        step_limit: The step the plant may not integrate beyond (lockstep, paced), if one holds.
        step_limit_lapses: Step limits that lapsed unrenewed.
        resumed_at: The step a restarted plant resumed at, if it did.
        loop: Its driver's loop timing (None where the driver keeps none).
        extra: What the driver adds beside (scheduling, resends, its Zenoh runtime), unchecked.
    """

    part: str
    k: int
    steps: int
    late_commands: tuple[int, ...]
    longest_late_streak: tuple[int, ...]
    command_periods: tuple[int, ...]
    pd_loop: str
    braked_steps: int
    cmd_timeout_steps: int | None
    command_success_rate: tuple[float | None, ...]
    wrench: tuple[float, ...]
    rejected: Mapping[str, int] = field(default_factory=dict)
    last_reason: Mapping[str, str] = field(default_factory=dict)
    safe_stop: SafeStop | None = None
    lost_brake: LostBrake | None = None
    events: tuple[PlantEvent, ...] = ()
    links: Mapping[str, LinkCounts] = field(default_factory=dict)
    late_pushes: int = 0
    step_limit: int | None = None
    step_limit_lapses: int = 0
    resumed_at: int | None = None
    loop: LoopTiming | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def late_share(self) -> float | None:
        """The share of command periods integrated with a held command, over every joint; None before any.

        A command period is a control step with ``--pd-loop agent`` and a decoupler period with ``drive``.
        """
        return late_share_of(self.late_commands, self.command_periods)

    @property
    def braked_at_end(self) -> bool:
        """Whether the brakes still hold the arm: a lost command's brake, or a safe stop."""
        return self.lost_brake is not None or self.safe_stop is not None


@dataclass(frozen=True)
class AgentStats:
    """One joint agent's statistics.

    Attributes:
        part: "agent<i>".
        steps: Commands computed; held_commands: commands it could not compute in time.
        peer_age_ms: By peer, the age of the sample in use at the newest step [ms] (None before any).
        stale_peer_steps, unseen_peer_steps: Steps with a peer's sample older than scheduled, or none yet.
        joined_at: The step it joined at (a restarted agent: after 0).
        dropped_peers: By peer, why its decoupler terms are dropped now.
        dropped_peer_steps: By peer, steps its decoupler terms were dropped.
        peer_timeout_steps: The peer timeout [steps]; braked_steps: steps the plant said it was braked.
        newest_step, newest_q: The newest sensing's step and own angle [rad].
        events: The newest tokens seen vanishing or appearing and peers dropped and restored, oldest first.
        gains_version: The version of the row in force; decoupler: whether its decoupler is on.
        links: What each impaired link did, by link.
        plant_source, orchestrator_source: The sessions it takes sensing and gain rows from (None: none yet).
        second_senders: By role ("plant", "orchestrator"), the valid messages refused for coming from another
            session than the one followed: a second plant or orchestrator on the arm.
        loop: Its driver's loop timing (None where the driver keeps none).
        extra: What the driver adds beside (scheduling), unchecked.
    """

    part: str
    steps: int
    held_commands: int
    stale_peer_steps: int
    unseen_peer_steps: int
    peer_timeout_steps: int
    braked_steps: int
    rejected: Mapping[str, int] = field(default_factory=dict)
    last_reason: Mapping[str, str] = field(default_factory=dict)
    peer_age_ms: Mapping[str, float | None] = field(default_factory=dict)
    joined_at: int | None = None
    dropped_peers: Mapping[str, str] = field(default_factory=dict)
    dropped_peer_steps: Mapping[str, int] = field(default_factory=dict)
    newest_step: int | None = None
    newest_q: float | None = None
    events: tuple[AgentEvent, ...] = ()
    gains_version: int | None = None
    decoupler: bool | None = None
    links: Mapping[str, LinkCounts] = field(default_factory=dict)
    plant_source: str | None = None
    orchestrator_source: str | None = None
    second_senders: Mapping[str, int] = field(default_factory=dict)
    loop: LoopTiming | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class EstimatedWrench:
    """The orchestrator's newest estimate of the wrench at the tip, from the joint torques, at step ``k``."""

    k: int
    force: tuple[float, ...]  # [N]
    torque: tuple[float, ...]  # [N m]
    residual_nm: tuple[float, ...] | None  # per joint, what the estimate leaves unexplained of its torque [N m]


@dataclass(frozen=True)
class DesiredImpedance:
    """The impedance the orchestrator distributes: stiffness and damping per task coordinate, the equilibrium."""

    stiffness: tuple[float, ...]
    damping: tuple[float, ...]
    q0: tuple[float, ...]  # [rad]
    decoupler: bool


@dataclass(frozen=True)
class OrchestratorStats:
    """The orchestrator's statistics.

    Attributes:
        part: "orchestrator".
        version: The newest rows' version; distributions: rows distributed.
        set_count: `dic set` requests applied; pending_sets, late_sets: waiting, and come after their step.
        pending_bases, evicted_bases: Basis postures waiting for their angles, and given up.
        estimates: Wrench estimates published; wrench_estimate: the newest.
        desired: The impedance in force.
        links: What each impaired link did, by link.
    """

    part: str
    version: int
    distributions: int
    set_count: int
    pending_bases: int
    pending_sets: int
    late_sets: int
    evicted_bases: int
    estimates: int
    desired: DesiredImpedance
    wrench_estimate: EstimatedWrench | None = None
    rejected: Mapping[str, int] = field(default_factory=dict)
    last_reason: Mapping[str, str] = field(default_factory=dict)
    links: Mapping[str, LinkCounts] = field(default_factory=dict)
    extra: Mapping[str, Any] = field(default_factory=dict)


PartStats = PlantStats | AgentStats | OrchestratorStats
T = TypeVar("T")


def stats_type(part: str) -> type[PlantStats] | type[AgentStats] | type[OrchestratorStats] | None:
    """The statistics' type of the part named ``part`` ("plant", "orchestrator", "agent<i>"); None for another."""
    if part == "plant":
        return PlantStats
    if part == "orchestrator":
        return OrchestratorStats
    if part.startswith("agent") and part[5:].isdigit():
        return AgentStats
    return None


def links_of(counters: Mapping[str, Mapping[str, int]]) -> dict[str, LinkCounts]:
    """The impairment layer's counters (``Bus.counters()``) by link, typed."""
    return {link: LinkCounts(**c) for link, c in counters.items()}


def loop_timing(extra: dict[str, Any]) -> LoopTiming | None:
    """Take the driver's loop timing out of ``extra`` (a ``plain_extra``), typed; None where it put none."""
    loop = extra.pop("loop", None)
    return None if loop is None else _build(LoopTiming, loop, "loop")


def plain_extra(extra: Mapping[str, Any]) -> dict[str, Any]:
    """What a driver put beside a part's statistics, as plain data (an object with ``snapshot()``: its snapshot)."""
    items = list(extra.items())  # copied at once: the driver adds keys while a query (another thread) reads
    return {str(k): plain(v.snapshot() if hasattr(v, "snapshot") else v) for k, v in items}


def stats_to_map(stats: PartStats) -> dict[str, Any]:
    """The wire map of ``stats``: a key per field (tuples as lists), ``extra``'s keys beside them."""
    out = {f.name: plain(getattr(stats, f.name)) for f in dataclasses.fields(stats) if f.name != "extra"}
    for key, value in stats.extra.items():
        out.setdefault(key, value)
    return out


def encode_stats(stats: PartStats) -> bytes:
    """``stats`` as the msgpack map `stats/<part>` answers."""
    return _pack(stats_to_map(stats))


def stats_from_map(part: str, data: Any) -> PartStats:
    """The statistics of ``part`` from their map; WireError naming the field that is missing or of a wrong type."""
    cls = stats_type(part)
    if cls is None:
        raise WireError(f"{part!r} is not a part with statistics (plant, orchestrator, agent<i>)")
    stats = _build(cls, data, "stats")
    if stats.part != part:
        raise WireError(f"statistics of {stats.part!r} where {part!r}'s were expected")
    return stats


def decode_stats(part: str, payload: bytes) -> PartStats:
    """Decode and check what `stats/<part>` answered; WireError with the reason on anything malformed."""
    return stats_from_map(part, _unpack(payload))


# --- the checks, from the fields' types --------------------------------------------------------------------


def plain(value: Any) -> Any:
    """A statistics value as plain data: dataclasses as maps, tuples as lists (what the wire and JSON carry)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple | list):
        return [plain(v) for v in value]
    if isinstance(value, Mapping):
        return {k: plain(v) for k, v in value.items()}
    return value


@cache
def _hints(cls: Any) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _build(cls: type[T], data: Any, what: str) -> T:
    """An instance of the dataclass ``cls`` from the map ``data``; the keys it has no field for go to ``extra``."""
    if not isinstance(data, Mapping):
        raise WireError(f"{what} must be a map, got {type(data).__name__}")
    hints = _hints(cast(Any, cls))
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        if f.name == "extra":
            continue
        if f.name not in data:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise WireError(f"{what} has no {f.name!r}")
            continue
        values[f.name] = _check(hints[f.name], data[f.name], f"{what}.{f.name}")
    if "extra" in names:
        values["extra"] = {k: v for k, v in data.items() if k not in names}
    elif set(data) - names:
        raise WireError(f"{what} has unknown fields {sorted(set(data) - names)}")
    return cls(**values)


def _check(hint: Any, value: Any, what: str) -> Any:
    """``value`` checked against the type ``hint`` (and converted: lists to tuples, maps to dataclasses)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is Any:
        return value
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        inner = [a for a in args if a is not type(None)]
        if len(inner) > 1 and all(a in EVENT_TYPES for a in inner):
            return _event(inner, value, what)
        return _check(inner[0] if len(inner) == 1 else Any, value, what)
    if hint is bool:
        if not isinstance(value, bool):
            raise WireError(f"{what} must be true or false, got {type(value).__name__}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise WireError(f"{what} must be an integer, got {type(value).__name__}")
        return value
    if hint is float:  # NaN and inf pass: statistics report what happened (a safe stop on a NaN velocity too)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise WireError(f"{what} must be a number, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise WireError(f"{what} must be a string, got {type(value).__name__}")
        return value
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise WireError(f"{what} must be a list, got {type(value).__name__}")
        return tuple(_check(args[0], v, f"{what}[{i}]") for i, v in enumerate(value))
    if origin is Mapping:
        if not isinstance(value, Mapping):
            raise WireError(f"{what} must be a map, got {type(value).__name__}")
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise WireError(f"{what} must have string keys, got {k!r}")
            out[k] = _check(args[1], v, f"{what}[{k!r}]")
        return out
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return _build(hint, value, what)
    raise TypeError(f"no check for the type {hint!r} of {what}")  # a field this module cannot check: our bug


def _event(types_: list[Any], value: Any, what: str) -> Any:
    """One event of a part's ``events``: the type among ``types_`` whose kinds hold its ``event`` tag."""
    if not isinstance(value, Mapping):
        raise WireError(f"{what} must be a map, got {type(value).__name__}")
    kind = value.get("event")
    for cls in types_:
        if kind in cls.KINDS:
            return _build(cls, value, what)
    kinds = [k for cls in types_ for k in cls.KINDS]
    raise WireError(f"{what}.event must be one of {kinds}, got {kind!r}")
