"""Resolved system configuration: defaults live here, in one frozen dataclass.

The orchestrator owns the resolved configuration and serves it on
``dic/<arm>/config``; the plant and the agents fetch it at start, so every
process runs with the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, asdict, dataclass, fields
from typing import Any

from coupler.path import SHAPES as PATH_SHAPES
from coupler.path import PathSpec
from dicontrol.common.errors import ConfigError
from dicontrol.model.robots import get_robot
from dicontrol.model.surfaces import DEFAULT_TIP_RADIUS, Surface, parse_surfaces
from dicontrol.protocol.keys import DEFAULT_ARM

MODES = ("lockstep", "realtime")
PD_LOOPS = ("agent", "drive")
REDUNDANCY = ("augmented", "nullspace")
PEER_HOLDS = ("zero", "first", "second")
# Upper bounds of the task impedance, so that J^T K J stays within the gain rows' bound (wire.MAX_GAIN)
# for arms of a few metres: |J| <= reach.
MAX_STIFFNESS = 1e5  # [N/m] or [N m/rad]
MAX_DAMPING = 1e4  # [N s/m] or [N m s/rad]
MAX_INERTIA = 1e3  # added task inertia [kg] or [kg m^2]


@dataclass(frozen=True)
class SystemConfig:
    """Every number the processes share.

    Attributes:
        robot: Catalogue name of the robot.
        arm: Arm id; all keys live under ``dic/<arm>/``.
        stiffness: Diagonal of K_x in task order, [N/m] or [N m/rad].
        damping: Diagonal of B_x in task order, [N s/m] or [N m s/rad].
        q0: Equilibrium in [rad], shape (n,); also the start posture unless q_start is set.
        q_start: Posture the plant starts in [rad], shape (n,); None means q0.
        decoupler: Whether agents add the off-diagonal terms (eq. 8, second term).
        mode: ``"lockstep"`` (the plant waits for every command; reproducible bit for bit)
            or ``"realtime"`` (the plant steps on the wall clock and never waits).
        pd_loop: Where each joint's PD and torque loops run: ``"agent"`` (in its agent's process,
            every control step: a command per step over the bus) or ``"drive"`` (in the joint's
            drive, simulated by the plant every control step, as the paper's analog PD; the agent
            sends a drive command of set-point, gains and feed-forward every decoupler period).
        drive_lead_steps: With ``pd_loop`` drive: control steps from the sensing a drive command is
            computed from to the step it applies at, 1 to a decoupler period; None: a whole period (in
            real time the command then has the period to arrive; fewer steps act on fresher data).
        rate_hz: Control rate of the PD and torque loops (the agents' or the drives'), [Hz].
        physics_rate_hz: MuJoCo integration rate, an integer multiple of rate_hz.
        decoupler_rate_hz: Rate at which agents publish their angle and refresh the
            decoupler; rate_hz must be an integer multiple of it.
        schedule_rate_hz: Rate at which the orchestrator recomputes Z_theta from the
            posture (gain scheduling); decoupler_rate_hz must be a multiple of it.
        peer_latency_steps: Control steps between a peer publishing its angle and
            the decoupler using it (>= 1: a separate process cannot do better).
        peer_hold: How the decoupler fills in peer data between refreshes: "zero"
            holds the last sample (the paper), "first" carries the angle forward with
            the sampled velocity, "second" carries angle and velocity forward with the
            sampled acceleration as well.
        stiffness_correction: The orchestrator moves each row's equilibrium by eq. 41
            (theta + J^-1 dx) from the measured posture, correcting the stiffness
            error of large displacements (section 4).
        inertia: Diagonal of the added task inertia M_x in task order, [kg] or [kg m^2]
            (inertia shaping, eq. 18: the tip feels D + M_x, eq. 24); None adds none.
        acceleration_filter_s: Time constant of the agents' acceleration estimate [s].
        redundancy: How a redundant arm's self-motion is held: "augmented" (the
            extra task coordinate is controlled like the others, J square) or
            "nullspace" (the extra coordinate is dropped from the task and its
            stiffness/damping act on the self-motion, coupler.redundancy).
        path: Move the equilibrium along "line" or "circle" (in the first two task
            coordinates), the orchestrator rescheduling as it goes; None holds q0.
        path_amplitude_m: Length of the line / radius of the circle [m].
        path_period_s: Duration of the path [s].
        path_start_s: Simulation time at which the path starts [s].
        path_feedforward: Rows carry the equilibrium's velocity along the path (eq. 10's
            theta_dot_d); agents move q_d with it between rows and damp relative to it.
        state_rate_hz: Rate of ``plant/state`` and ``plant/ee`` in simulation time.
        duration_s: Simulation seconds to run; None runs until stopped.
        torque_kp: Proportional gain of the inner torque loop [-].
        torque_ki_per_s: Integral gain of the inner torque loop [1/s].
        torque_rate_limit_nm_per_s: Largest rate of change of each agent's desired torque, the
            impedance law's output before the inner torque loop [N m/s] (franka_ros: 1 N m per
            1 ms step, 1000 N m/s); None: no limit.
        set_filter_per_step: How far, per control step, each agent moves its stiffness and damping
            rows and its equilibrium towards those of a ``dic set`` change (a first-order filter,
            x += a (x_target - x); franka_ros's example uses 0.005 at 1 kHz); 1: at once.
        velocity_limit_scale: Each joint's velocity limit is the robot's times this; a joint
            beyond its limit makes the plant stop the arm (safe stop); None: no limit.
        peer_timeout_s: A peer agent's angle older than this [s] (or its liveliness token gone)
            counts as lost: each agent then drops that peer's decoupler terms until fresh data
            comes. Never less than the age a sample may reach on schedule plus one decoupler period.
        cmd_timeout_s: A joint whose newest command is older than this [s] (beyond the largest delay
            the impairments put on the command links) counts as lost: the plant holds its last
            command until then (libfranka stops after 20 lost packets at 1 kHz), then engages every
            joint's brake; None: never.
        brake_release_s: A brake engaged for a lost command (or a resumed plant) is released once
            every joint has sent a command since and, for this long [s], no joint's newest command
            has been older than half the command timeout (late commands, a step or two old, do not
            hold the brakes: in real time here a third of them may be late).
        max_force_n: Bound on each external force component accepted, [N].
        max_torque_nm: Bound on each external torque component accepted, [N m].
        impairments: Link impairments, as dicontrol.config.impairments.Rule dicts, applied in order.
        estimate_rate_hz: Rate of the wrench estimate asked for [Hz]: each agent sends its external torque,
            and the orchestrator its estimate, at ``estimate_rate_fitted_hz``, the rate nearest this one
            that divides decoupler_rate_hz (``estimate_rate_note`` says when the two differ); None: no
            estimate.
            10 Hz by default: at the decoupler's 100 Hz the extra messages doubled the late share of
            panda's drives in real time on two cores (1.5 to 3.0 %, 6.8 to 14.2 %, side by side).
        environment: Surfaces the arm can touch, as dicontrol.model.surfaces specifications
            (``wall:normal=-x,offset=0.52,stiffness=20000,damping=50,friction=0.3``), in order.
        tip_radius_m: Radius of the sphere at the end-effector site that touches them [m].
        seed: Seed of every impairment's random draws (one generator per link).
    """

    robot: str
    stiffness: tuple[float, ...]
    damping: tuple[float, ...]
    q0: tuple[float, ...]
    arm: str = DEFAULT_ARM
    q_start: tuple[float, ...] | None = None
    decoupler: bool = True
    mode: str = "lockstep"
    pd_loop: str = "agent"
    drive_lead_steps: int | None = None
    rate_hz: float = 1000.0
    physics_rate_hz: float = 2000.0
    decoupler_rate_hz: float = 100.0
    schedule_rate_hz: float = 10.0
    peer_latency_steps: int = 1
    peer_hold: str = "zero"
    stiffness_correction: bool = False
    redundancy: str = "augmented"
    inertia: tuple[float, ...] | None = None
    # Low-pass of each agent's own acceleration estimate for inertia shaping. Measured on planar3r
    # (in-process, M_x = diag of the arm's task inertia): 2 ms goes unstable at half of it, 20 ms
    # holds at all of it (docs/theory.md, inertia shaping).
    acceleration_filter_s: float = 0.02
    path: str | None = None
    path_amplitude_m: float = 0.05
    path_period_s: float = 4.0
    path_start_s: float = 2.0
    path_feedforward: bool = True
    state_rate_hz: float = 200.0
    duration_s: float | None = None
    # Inner torque loop against a 2 ms actuator lag at 1 kHz: kp = 4 is unstable, so kp = 2
    # keeps a gain margin of 2; ki = 1000/s removes 0.4 N m of friction in about 10 ms.
    torque_kp: float = 2.0
    torque_ki_per_s: float = 1000.0
    torque_rate_limit_nm_per_s: float | None = 1000.0
    set_filter_per_step: float = 0.005
    velocity_limit_scale: float | None = 1.0
    # A loaded machine stalls a part for tens of ms now and then (real time here: up to 58 steps in a row
    # with a held command on panda at normal priority): 20 steps would stop the arm without any fault.
    peer_timeout_s: float = 0.1
    cmd_timeout_s: float | None = 0.2
    brake_release_s: float = 0.1
    max_force_n: float = 500.0
    max_torque_nm: float = 100.0
    impairments: tuple[dict[str, Any], ...] = ()
    estimate_rate_hz: float | None = 10.0
    environment: tuple[str, ...] = ()
    tip_radius_m: float = DEFAULT_TIP_RADIUS
    seed: int = 0

    def __post_init__(self) -> None:
        spec = get_robot(self.robot)
        n = spec.joints
        check_impedance(self.robot, self.stiffness, self.q0, self.inertia)
        _check_list("damping", self.damping, len(spec.task), spec.task, positive=True, upper=MAX_DAMPING)
        if self.q_start is not None:
            _check_list("q_start", self.q_start, n, tuple(f"q{i + 1}" for i in range(n)), positive=False)
        if self.mode not in MODES:
            raise ConfigError(f"mode {self.mode!r} is not available; valid modes: {', '.join(MODES)}")
        if self.pd_loop not in PD_LOOPS:
            raise ConfigError(f"pd_loop {self.pd_loop!r} is not a place for the PD loop; valid: {', '.join(PD_LOOPS)}")
        lead = self.drive_lead_steps
        if lead is not None and self.pd_loop != "drive":
            raise ConfigError(
                f"drive_lead_steps ({lead!r}) is the drives' lead: it needs pd_loop drive, not {self.pd_loop!r}"
            )
        if lead is not None and (
            isinstance(lead, bool) or not isinstance(lead, int) or not 1 <= lead <= self.decoupler_period_steps
        ):
            raise ConfigError(
                f"drive_lead_steps must be an integer from 1 to the decoupler period "
                f"({self.decoupler_period_steps} steps), got {lead!r}"
            )
        if not self.arm or "/" in self.arm or "*" in self.arm:
            raise ConfigError(f"arm id {self.arm!r} must be non-empty without '/' or '*'")
        for name in (
            "rate_hz",
            "physics_rate_hz",
            "decoupler_rate_hz",
            "schedule_rate_hz",
            "state_rate_hz",
            "torque_ki_per_s",
            "max_force_n",
            "max_torque_nm",
            "acceleration_filter_s",
            "peer_timeout_s",
            "brake_release_s",
        ):
            value = getattr(self, name)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not (math.isfinite(value) and value > 0)
            ):
                raise ConfigError(f"{name} must be a positive number, got {value!r}")
        for name in ("torque_rate_limit_nm_per_s", "velocity_limit_scale", "cmd_timeout_s"):
            value = getattr(self, name)
            if value is not None and (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not (math.isfinite(value) and value > 0)
            ):
                raise ConfigError(f"{name} must be a positive number or None (no limit), got {value!r}")
        a = self.set_filter_per_step
        if isinstance(a, bool) or not isinstance(a, int | float) or not (math.isfinite(a) and 0 < a <= 1):
            raise ConfigError(f"set_filter_per_step must be in (0, 1], got {a!r}")
        if not (math.isfinite(self.torque_kp) and self.torque_kp >= 0):
            raise ConfigError(f"torque_kp must be >= 0, got {self.torque_kp!r}")
        _check_multiple("physics_rate_hz", self.physics_rate_hz, "rate_hz", self.rate_hz)
        _check_multiple("rate_hz", self.rate_hz, "decoupler_rate_hz", self.decoupler_rate_hz)
        _check_multiple("decoupler_rate_hz", self.decoupler_rate_hz, "schedule_rate_hz", self.schedule_rate_hz)
        e = self.estimate_rate_hz
        if e is not None:
            if isinstance(e, bool) or not isinstance(e, int | float) or not (math.isfinite(e) and e > 0):
                raise ConfigError(f"estimate_rate_hz must be a positive number or None (no estimate), got {e!r}")
        if self.state_rate_hz > self.rate_hz:
            raise ConfigError(f"state_rate_hz {self.state_rate_hz} exceeds rate_hz {self.rate_hz}")
        if not (isinstance(self.peer_latency_steps, int) and 1 <= self.peer_latency_steps):
            raise ConfigError(f"peer_latency_steps must be an integer >= 1, got {self.peer_latency_steps!r}")
        if self.peer_hold not in PEER_HOLDS:
            raise ConfigError(f"peer_hold {self.peer_hold!r} is not a hold; valid: {', '.join(PEER_HOLDS)}")
        if self.redundancy not in REDUNDANCY:
            raise ConfigError(
                f"redundancy {self.redundancy!r} is not a way to hold the self-motion; valid: {', '.join(REDUNDANCY)}"
            )
        if self.redundancy == "nullspace" and spec.extra is None:
            raise ConfigError(f"redundancy 'nullspace' needs a redundant arm; {self.robot} has no extra coordinate")
        if (
            self.redundancy == "nullspace"
            and self.inertia is not None
            and spec.extra is not None
            and self.inertia[spec.task.index(spec.extra)] != 0
        ):
            raise ConfigError(
                f"inertia on {spec.extra} has no meaning under redundancy 'nullspace' (the coordinate "
                "is not controlled); give it 0"
            )
        if self.path is not None and self.path not in PATH_SHAPES:
            raise ConfigError(f"path {self.path!r} is not a shape; valid: {', '.join(PATH_SHAPES)}")
        for name in ("path_amplitude_m", "path_period_s"):
            if not (math.isfinite(getattr(self, name)) and getattr(self, name) > 0):
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)!r}")
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ConfigError(f"duration_s must be positive, got {self.duration_s!r}")
        self.surfaces  # noqa: B018 (checks every specification)
        r = self.tip_radius_m
        if isinstance(r, bool) or not isinstance(r, int | float) or not (math.isfinite(r) and 0 < r <= 0.1):
            raise ConfigError(f"tip_radius_m must be in (0, 0.1] m, got {r!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"seed must be an integer >= 0, got {self.seed!r}")
        rules = self.impairment_rules
        for rule in rules:
            for what, index in (("joint", rule.src), ("joint", rule.dst)):
                if index is not None and not 0 <= index < n:
                    raise ConfigError(
                        f"impairment on {rule.link} names {what} {index}, which {self.robot} does not "
                        f"have; valid: 0..{n - 1} or *"
                    )
        if rules:
            from dicontrol.config.impairments import concrete_links, resolve

            for link in concrete_links(n):
                resolve(rules, *link)  # each link's combined rules must be possible

    @property
    def impairment_rules(self) -> tuple[Any, ...]:
        """The impairments as dicontrol.config.impairments.Rule values (checked)."""
        from dicontrol.config.impairments import Rule

        return tuple(Rule.from_dict(d) for d in self.impairments)

    @property
    def surfaces(self) -> tuple[Surface, ...]:
        """The environment's surfaces, parsed (ConfigError naming a bad specification)."""
        return parse_surfaces(self.environment)

    @property
    def controlled_task(self) -> tuple[int, ...]:
        """Indices of the task coordinates the impedance controls: all but the extra one under nullspace."""
        spec = get_robot(self.robot)
        if self.redundancy == "nullspace":
            return tuple(i for i, c in enumerate(spec.task) if c != spec.extra)
        return tuple(range(len(spec.task)))

    # Derived step counts: everything in lockstep is counted in control steps k.
    @property
    def path_spec(self) -> PathSpec | None:
        """The equilibrium's path, or None when it is held at q0."""
        if self.path is None:
            return None
        return PathSpec(self.path, self.path_amplitude_m, self.path_period_s, self.path_start_s, self.path_feedforward)

    @property
    def start_posture(self) -> tuple[float, ...]:
        """Where the plant starts, at rest [rad]."""
        return self.q0 if self.q_start is None else self.q_start

    @property
    def dt(self) -> float:
        """Control period in [s]."""
        return 1.0 / self.rate_hz

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return round(self.physics_rate_hz / self.rate_hz)

    @property
    def decoupler_period_steps(self) -> int:
        """Control steps between two angle publications / decoupler refreshes."""
        return round(self.rate_hz / self.decoupler_rate_hz)

    @property
    def command_period_steps(self) -> int:
        """Control steps between two commands of one agent: 1 (``pd_loop`` agent) or a decoupler period (drive)."""
        return self.decoupler_period_steps if self.pd_loop == "drive" else 1

    @property
    def drive_lead(self) -> int:
        """Steps from an agent's sensing to the step its command applies at: 0 (agent), else drive_lead_steps or R."""
        if self.pd_loop != "drive":
            return 0
        return self.decoupler_period_steps if self.drive_lead_steps is None else self.drive_lead_steps

    @property
    def estimate_rate_fitted_hz(self) -> float | None:
        """The wrench estimate's rate [Hz]: the one asked for where it divides the decoupler's, else the nearest
        that does (``fitted_estimate_rate_hz``); None: no estimate."""
        e = self.estimate_rate_hz
        return None if e is None else fitted_estimate_rate_hz(self.decoupler_rate_hz, e)

    @property
    def estimate_rate_note(self) -> str | None:
        """A sentence saying that the estimate runs at another rate than the one asked for, or None."""
        asked, fitted = self.estimate_rate_hz, self.estimate_rate_fitted_hz
        if asked is None or fitted is None or fitted == asked:
            return None
        return (
            f"the wrench estimate runs at {fitted:.4g} Hz, the rate nearest estimate_rate_hz ({asked:g} Hz) "
            f"that divides decoupler_rate_hz ({self.decoupler_rate_hz:g} Hz)"
        )

    @property
    def estimate_period_steps(self) -> int | None:
        """Control steps between two external torques of an agent (a multiple of the decoupler period), or None."""
        fitted = self.estimate_rate_fitted_hz
        return None if fitted is None else self.decoupler_period_steps * round(self.decoupler_rate_hz / fitted)

    @property
    def schedule_period_steps(self) -> int:
        """Control steps between two gain rows (k_apply is a multiple of this)."""
        return round(self.rate_hz / self.schedule_rate_hz)

    @property
    def schedule_lead_steps(self) -> int:
        """Steps between the posture sample a gain row is computed from and the step it applies.

        Half a schedule period, rounded down to whole decoupler periods (angles are
        only published every decoupler period), and at least one decoupler period.
        """
        R, S = self.decoupler_period_steps, self.schedule_period_steps
        return max(R, (S // 2) // R * R)

    def is_basis_step(self, k: int) -> bool:
        """Whether the posture at control step ``k`` is one a gain row is computed from (a basis step).

        Basis steps are schedule_lead_steps before each multiple of the schedule period; agents send
        their angle of these steps, and of no other, to the orchestrator.
        """
        return (k + self.schedule_lead_steps) % self.schedule_period_steps == 0

    @property
    def state_period_steps(self) -> int:
        """Control steps between two ``plant/state`` messages."""
        return max(1, int(self.rate_hz // self.state_rate_hz))

    @property
    def cmd_timeout_steps(self) -> int | None:
        """How old [steps] a joint's newest command may be before the plant brakes (beyond any link delay)."""
        return None if self.cmd_timeout_s is None else max(1, round(self.cmd_timeout_s * self.rate_hz))

    @property
    def brake_release_steps(self) -> int:
        """Consecutive steps with every joint's commands flowing that release a lost-command brake."""
        return max(1, round(self.brake_release_s * self.rate_hz))

    @property
    def total_steps(self) -> int | None:
        """Number of control steps to run, or None for no limit."""
        return None if self.duration_s is None else round(self.duration_s * self.rate_hz)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for msgpack/JSON (tuples become lists)."""
        d = asdict(self)
        for key in ("stiffness", "damping", "q0", "q_start", "inertia"):
            if d[key] is not None:
                d[key] = list(d[key])
        d["impairments"] = [dict(r) for r in self.impairments]
        d["environment"] = list(self.environment)
        return d

    @classmethod
    def from_dict(cls, data: Any) -> SystemConfig:
        """Rebuild from ``to_dict`` output; raise ConfigError on unknown or bad fields."""
        if not isinstance(data, dict):
            raise ConfigError(f"configuration must be a map, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = {str(k) for k in data} - known
        if unknown:
            raise ConfigError(f"unknown configuration fields {sorted(unknown)}; valid: {sorted(known)}")
        values = dict(data)
        try:
            for key in ("stiffness", "damping", "q0", "q_start", "inertia"):
                if values.get(key) is not None:
                    values[key] = tuple(float(v) for v in values[key])
            if "impairments" in values:
                values["impairments"] = tuple(dict(r) for r in values["impairments"])
            if isinstance(values.get("environment"), list):
                values["environment"] = tuple(values["environment"])
            return cls(**values)
        except (TypeError, ValueError) as exc:
            if isinstance(exc, ConfigError):
                raise
            raise ConfigError(f"bad configuration: {exc}") from exc


def default_of(name: str) -> Any:
    """SystemConfig's default of field ``name``: the one source of every default the command line shows."""
    for f in fields(SystemConfig):
        if f.name == name:
            if f.default is MISSING:
                raise KeyError(f"SystemConfig.{name} has no default")
            return f.default
    raise KeyError(f"SystemConfig has no field {name!r}")


def check_impedance(
    robot: str, stiffness: tuple[float, ...], q0: tuple[float, ...], inertia: tuple[float, ...] | None = None
) -> None:
    """What a damping is computed from: one positive stiffness per task coordinate [N/m, N m/rad], one angle
    per joint [rad], one added inertia >= 0 per task coordinate [kg, kg m^2] if any; ConfigError says what
    is wrong."""
    spec = get_robot(robot)
    n, m = spec.joints, len(spec.task)
    _check_list("stiffness", stiffness, m, spec.task, positive=True, upper=MAX_STIFFNESS)
    _check_list("q0", q0, n, tuple(f"q{i + 1}" for i in range(n)), positive=False)
    if inertia is not None:
        _check_list("inertia", inertia, m, spec.task, positive=False, upper=MAX_INERTIA)
        if min(inertia) < 0:
            raise ConfigError(f"inertia must be >= 0 on every task coordinate (an added mass), got {list(inertia)}")


def _check_list(
    name: str,
    values: tuple[float, ...],
    length: int,
    labels: tuple[str, ...],
    positive: bool,
    upper: float | None = None,
) -> None:
    if len(values) != length:
        raise ConfigError(f"{name} needs {length} values ({', '.join(labels)}), got {len(values)}: {list(values)}")
    for label, v in zip(labels, values, strict=False):
        if not isinstance(v, float | int) or not math.isfinite(v):
            raise ConfigError(f"{name} for {label} must be a finite number, got {v!r}")
        if positive and v <= 0:
            raise ConfigError(f"{name} for {label} must be > 0, got {v}")
        if upper is not None and v > upper:
            raise ConfigError(f"{name} for {label} must be at most {upper:g}, got {v:g}")


def fitted_estimate_rate_hz(decoupler_rate_hz: float, estimate_rate_hz: float) -> float:
    """The rate nearest ``estimate_rate_hz`` that divides ``decoupler_rate_hz`` [Hz].

    The estimate is sent once every m decoupler periods, m an integer >= 1, so its rate is
    ``decoupler_rate_hz / m``: the asked rate where it is one of these (to 1e-9 of a period), else
    the nearer of its two neighbours (on a tie the lower, fewer messages); the decoupler's own rate
    where more was asked. Both rates positive, in [Hz].
    """
    ratio = decoupler_rate_hz / estimate_rate_hz
    if ratio <= 1:
        return float(decoupler_rate_hz)
    if abs(ratio - round(ratio)) <= 1e-9:
        return float(estimate_rate_hz)
    faster, slower = decoupler_rate_hz / math.floor(ratio), decoupler_rate_hz / math.ceil(ratio)
    return slower if abs(slower - estimate_rate_hz) <= abs(faster - estimate_rate_hz) else faster


def _check_multiple(big_name: str, big: float, small_name: str, small: float) -> None:
    ratio = big / small
    if ratio < 1 or abs(ratio - round(ratio)) > 1e-9:
        raise ConfigError(f"{big_name} ({big:g}) must be an integer multiple of {small_name} ({small:g})")
