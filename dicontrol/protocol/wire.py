"""The wire protocol: one encoder and one validating decoder per message kind.

Hot-path messages (sense, cmd, angle) are compact msgpack arrays whose first
element is the protocol version; the others are msgpack maps. Every decoder
raises WireError with a reason on anything malformed or out of range, so a
process can count the message and drop it. See docs/wire.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import msgpack

from dicontrol.common.errors import WireError

# 7: a push and a set request may name the step they apply at; the plant's step limit (lockstep);
# 6: the drive command (--pd-loop drive); 5: sensing says whether the brakes are on;
# 4: gain rows carry set_count; 3: every per-step message is stamped; 2: angle ddq, inertia_row
PROTOCOL_VERSION = 7
MAX_STEP = 2**62


def _unpack(payload: bytes) -> Any:
    try:
        return msgpack.unpackb(payload, raw=False, strict_map_key=True)
    except Exception as exc:  # msgpack raises several unrelated types
        raise WireError(f"not valid msgpack ({type(exc).__name__}: {exc})") from None


def _pack(obj: Any) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


def _num(value: Any, what: str) -> float:
    if type(value) is float and value - value == 0.0:  # the common case first: a finite float (inf - inf is nan)
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise WireError(f"{what} must be a number, got {type(value).__name__}")
    f = float(value)
    if not math.isfinite(f):
        raise WireError(f"{what} must be finite, got {f}")
    return f


def _step(value: Any, what: str = "k") -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < MAX_STEP:
        raise WireError(f"{what} must be a non-negative integer, got {value!r}")
    return value


def _vec(value: Any, n: int, what: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple):
        raise WireError(f"{what} must be a list of {n} numbers, got {type(value).__name__}")
    if len(value) != n:
        raise WireError(f"{what} must have {n} elements, got {len(value)}")
    return tuple(_num(v, f"{what}[{i}]") for i, v in enumerate(value))


def _array(payload: bytes, length: int, kind: str) -> list[Any]:
    obj = _unpack(payload)
    if not isinstance(obj, list) or not obj:
        raise WireError(f"{kind} must be an array of {length} elements")
    if type(obj[0]) is not int or obj[0] != PROTOCOL_VERSION:  # first: another version has another length
        raise WireError(f"{kind}: protocol version {obj[0]!r}, expected {PROTOCOL_VERSION}")
    if len(obj) != length:
        raise WireError(f"{kind} must be an array of {length} elements")
    return obj


def _str_keyed(obj: Any, kind: str) -> dict[str, Any]:
    if not isinstance(obj, dict):
        raise WireError(f"{kind} must be a map, got {type(obj).__name__}")
    bad = [k for k in obj if not isinstance(k, str)]
    if bad:
        raise WireError(f"{kind} has keys that are not strings: {bad[:3]!r}")
    return obj


def _map(payload: bytes, required: tuple[str, ...], kind: str, optional: tuple[str, ...] = ()) -> dict[str, Any]:
    obj = _str_keyed(_unpack(payload), kind)
    missing = [f for f in required if f not in obj]
    if missing:
        raise WireError(f"{kind} lacks fields {missing}")
    extra = sorted(set(obj) - set(required) - set(optional))
    if extra:
        raise WireError(f"{kind} has unknown fields {extra}; valid: {sorted(required + optional)}")
    return obj


# --- hot path --------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Sense:
    """Plant -> one agent: its joint's sensing at step k. Units rad, rad/s, N m.

    ``brake``: the plant's brakes hold the arm and commands are not applied (safe stop, lost command).
    """

    k: int
    t: float
    q: float
    dq: float
    tau: float
    brake: bool = False


def encode_sense(s: Sense) -> bytes:
    return _pack([PROTOCOL_VERSION, s.k, s.t, s.q, s.dq, s.tau, s.brake])


def decode_sense(payload: bytes) -> Sense:
    a = _array(payload, 7, "sense")
    if type(a[6]) is not bool:
        raise WireError(f"sense brake must be true or false, got {a[6]!r}")
    return Sense(_step(a[1]), _num(a[2], "t"), _num(a[3], "q"), _num(a[4], "dq"), _num(a[5], "tau"), a[6])


@dataclass(frozen=True, slots=True)
class Command:
    """Agent -> plant: actuator input u [N m] for step k (time t [s])."""

    k: int
    t: float
    u: float


def encode_command(c: Command) -> bytes:
    return _pack([PROTOCOL_VERSION, c.k, c.t, c.u])


def decode_command(payload: bytes, max_abs_u: float) -> Command:
    a = _array(payload, 4, "cmd")
    u = _num(a[3], "u")
    if abs(u) > max_abs_u:
        raise WireError(f"cmd u={u:g} N m beyond the bound {max_abs_u:g}")
    return Command(_step(a[1]), _num(a[2], "t"), u)


@dataclass(frozen=True, slots=True)
class DriveCommand:
    """Agent -> its joint's drive (``--pd-loop drive``): the drive's loop from control step k on.

    The drive computes kp (q_set + dq_set (k' - k) dt - q) + kd (dq_set - dq) + tau_ff at every step
    k' >= k until a newer command applies (joint_agent/drive.py).

    Attributes:
        k: First control step the command applies at.
        t: Simulation time of that step [s].
        q_set: Set-point at step k [rad].
        dq_set: Set-point velocity [rad/s].
        kp: Stiffness of the drive's PD [N m/rad] (the diagonal of the agent's row of K_theta).
        kd: Damping of the drive's PD [N m s/rad] (the diagonal of its row of B_theta).
        tau_ff: Feed-forward torque [N m]: the decoupler, gravity and inertia-shaping terms.
    """

    k: int
    t: float
    q_set: float
    dq_set: float
    kp: float
    kd: float
    tau_ff: float


MAX_GAIN = 1e6  # bound on any K_theta or B_theta entry a gain row may carry [N m/rad], [N m s/rad]
MAX_SETPOINT = 100.0  # [rad]: a set-point beyond is nonsense (joints without limits may turn a few times)
MAX_SETPOINT_VELOCITY = 100.0  # [rad/s]


def encode_drive(c: DriveCommand) -> bytes:
    return _pack([PROTOCOL_VERSION, c.k, c.t, c.q_set, c.dq_set, c.kp, c.kd, c.tau_ff])


def decode_drive(payload: bytes, max_abs_tau: float, max_gain: float = MAX_GAIN) -> DriveCommand:
    """Decode and check a drive command: finite, gains in [0, max_gain], |tau_ff| <= max_abs_tau [N m]."""
    a = _array(payload, 8, "drive")
    q_set, dq_set = _num(a[3], "q_set"), _num(a[4], "dq_set")
    kp, kd, tau_ff = _num(a[5], "kp"), _num(a[6], "kd"), _num(a[7], "tau_ff")
    if abs(q_set) > MAX_SETPOINT:
        raise WireError(f"drive q_set={q_set:g} rad beyond the bound {MAX_SETPOINT:g}")
    if abs(dq_set) > MAX_SETPOINT_VELOCITY:
        raise WireError(f"drive dq_set={dq_set:g} rad/s beyond the bound {MAX_SETPOINT_VELOCITY:g}")
    for name, gain in (("kp", kp), ("kd", kd)):
        if not 0.0 <= gain <= max_gain:
            raise WireError(f"drive {name}={gain:g} must be in [0, {max_gain:g}]")
    if abs(tau_ff) > max_abs_tau:
        raise WireError(f"drive tau_ff={tau_ff:g} N m beyond the bound {max_abs_tau:g}")
    return DriveCommand(_step(a[1]), _num(a[2], "t"), q_set, dq_set, kp, kd, tau_ff)


@dataclass(frozen=True, slots=True)
class Angle:
    """Agent -> peers (and, at basis steps, orchestrator): angle [rad], velocity [rad/s] and estimated
    acceleration [rad/s^2] at step k.

    The acceleration feeds the peers' inertia decoupler (inertia shaping, eq. 18).
    """

    k: int
    t: float
    q: float
    dq: float
    ddq: float = 0.0


def encode_angle(a: Angle) -> bytes:
    return _pack([PROTOCOL_VERSION, a.k, a.t, a.q, a.dq, a.ddq])


def decode_angle(payload: bytes) -> Angle:
    a = _array(payload, 6, "angle")
    return Angle(_step(a[1]), _num(a[2], "t"), _num(a[3], "q"), _num(a[4], "dq"), _num(a[5], "ddq"))


@dataclass(frozen=True, slots=True)
class ExternalTorque:
    """Agent -> orchestrator, every estimate period (``estimate_rate_hz``): its joint's angle q [rad] and
    external torque tau [N m] at step k: the model's gravity torque at the posture the agent holds minus its
    torque sensor's reading (quasi-static: a fast motion adds the link's inertial torques). The orchestrator
    combines the joints' into the wrench estimate."""

    k: int
    t: float
    q: float
    tau: float


def encode_external_torque(e: ExternalTorque) -> bytes:
    return _pack([PROTOCOL_VERSION, e.k, e.t, e.q, e.tau])


def decode_external_torque(payload: bytes) -> ExternalTorque:
    a = _array(payload, 5, "external_torque")
    return ExternalTorque(_step(a[1]), _num(a[2], "t"), _num(a[3], "q"), _num(a[4], "tau"))


# --- gains -------------------------------------------------------------------------


@dataclass(frozen=True)
class GainRow:
    """Orchestrator -> agent ``joint``: its row of K_theta and B_theta (eqs. 19-20).

    Attributes:
        version: Increases by one with every distribution.
        k_apply: First control step at which the row is used.
        t_apply: Simulation time of that step [s].
        joint: Index of the agent the row is for.
        stiffness_row: Row ``joint`` of K_theta, [N m/rad], shape (n,).
        damping_row: Row ``joint`` of B_theta, [N m s/rad], shape (n,).
        q_d: Equilibrium posture of all joints at t_apply [rad], shape (n,).
        decoupler: Whether to add the off-diagonal terms.
        dq_d: Velocity of the equilibrium [rad/s], shape (n,): zero for a fixed one;
            along a path the agent carries q_d forward with it until the next row.
        inertia_row: Row ``joint`` of M_theta = J^T M_x J [kg m^2], shape (n,), the
            added inertia of inertia shaping (eq. 18); empty or zeros for none.
        set_count: How many ``dic set`` requests the orchestrator had accepted when it
            computed the row; a row with a new count is reached smoothly (a first-order
            filter in the agent), any other row at once.
    """

    version: int
    k_apply: int
    t_apply: float
    joint: int
    stiffness_row: tuple[float, ...]
    damping_row: tuple[float, ...]
    q_d: tuple[float, ...]
    decoupler: bool
    dq_d: tuple[float, ...]
    inertia_row: tuple[float, ...] = ()
    set_count: int = 0


def encode_gains(g: GainRow) -> bytes:
    return _pack(
        {
            "v": PROTOCOL_VERSION,
            "version": g.version,
            "k_apply": g.k_apply,
            "t_apply": g.t_apply,
            "joint": g.joint,
            "stiffness_row": list(g.stiffness_row),
            "damping_row": list(g.damping_row),
            "q_d": list(g.q_d),
            "decoupler": g.decoupler,
            "dq_d": list(g.dq_d),
            "inertia_row": list(g.inertia_row) or [0.0] * len(g.q_d),
            "set_count": g.set_count,
        }
    )


def decode_gains(payload: bytes, joints: int, joint: int, max_gain: float = MAX_GAIN) -> GainRow:
    """Decode and check a gain row for agent ``joint`` of an arm with ``joints`` joints."""
    m = _map(
        payload,
        (
            "v",
            "version",
            "k_apply",
            "t_apply",
            "joint",
            "stiffness_row",
            "damping_row",
            "q_d",
            "decoupler",
            "dq_d",
            "inertia_row",
            "set_count",
        ),
        "gains",
    )
    if type(m["v"]) is not int or m["v"] != PROTOCOL_VERSION:
        raise WireError(f"gains: protocol version {m['v']!r}, expected {PROTOCOL_VERSION}")
    if type(m["joint"]) is not int or m["joint"] != joint:
        raise WireError(f"gains for joint {m['joint']!r} received by joint {joint}")
    if not isinstance(m["decoupler"], bool):
        raise WireError("gains: decoupler must be true or false")
    k_row = _vec(m["stiffness_row"], joints, "stiffness_row")
    b_row = _vec(m["damping_row"], joints, "damping_row")
    m_row = _vec(m["inertia_row"], joints, "inertia_row")
    for name, row in (("stiffness_row", k_row), ("damping_row", b_row), ("inertia_row", m_row)):
        if max(abs(v) for v in row) > max_gain:
            raise WireError(f"{name} has a gain beyond {max_gain:g}")
        if row[joint] < 0:
            raise WireError(f"{name}[{joint}] (the diagonal) must be >= 0, got {row[joint]:g}")
    return GainRow(
        _step(m["version"], "version"),
        _step(m["k_apply"], "k_apply"),
        _num(m["t_apply"], "t_apply"),
        joint,
        k_row,
        b_row,
        _vec(m["q_d"], joints, "q_d"),
        m["decoupler"],
        _vec(m["dq_d"], joints, "dq_d"),
        m_row,
        _step(m["set_count"], "set_count"),
    )


# --- public plant keys ---------------------------------------------------------------


@dataclass(frozen=True)
class Wrench:
    """External wrench at the end-effector site, world frame: force [N], torque [N m].

    ``k``: the plant step it applies from (it acts over that step and on), or None: from the step the
    plant integrates next. An experiment's client names the step, so that what it does to the arm is
    fixed in simulated time, the same in one process and over real processes.
    """

    force: tuple[float, float, float]
    torque: tuple[float, float, float]
    k: int | None = None


def encode_wrench(w: Wrench) -> bytes:
    m: dict[str, Any] = {"force": list(w.force), "torque": list(w.torque)}
    if w.k is not None:
        m["k"] = w.k
    return _pack(m)


def decode_wrench(payload: bytes, max_force_n: float, max_torque_nm: float) -> Wrench:
    m = _map(payload, ("force", "torque"), "wrench", optional=("k",))
    f = _vec(m["force"], 3, "force")
    t = _vec(m["torque"], 3, "torque")
    if max(abs(v) for v in f) > max_force_n:
        raise WireError(f"force {list(f)} N beyond the bound {max_force_n:g} N per component")
    if max(abs(v) for v in t) > max_torque_nm:
        raise WireError(f"torque {list(t)} N m beyond the bound {max_torque_nm:g} N m per component")
    k = m.get("k")
    return Wrench((f[0], f[1], f[2]), (t[0], t[1], t[2]), None if k is None else _step(k))


@dataclass(frozen=True)
class StepLimit:
    """An experiment's client -> a lockstep plant: integrate no step beyond ``through`` (None: no limit).

    ``push_k``: the step of the newest push the client sent before this limit (None: none); the limit holds
    only once that push is in, so a push always reaches the plant before the step it names. Over real
    processes this keeps the plant from running ahead of what the client has decided, which in one
    process the client's own stepping does.
    """

    through: int | None
    push_k: int | None = None


def encode_step_limit(s: StepLimit) -> bytes:
    return _pack({"through": s.through, "push_k": s.push_k})


def decode_step_limit(payload: bytes) -> StepLimit:
    m = _map(payload, ("through", "push_k"), "step limit")
    return StepLimit(
        None if m["through"] is None else _step(m["through"], "through"),
        None if m["push_k"] is None else _step(m["push_k"], "push_k"),
    )


def encode_state(k: int, t: float, q: list[float], dq: list[float], wrench: list[float]) -> bytes:
    return _pack({"k": k, "t": t, "q": q, "dq": dq, "wrench": wrench})


@dataclass(frozen=True)
class PlantState:
    """Ground truth at step k: q [rad], dq [rad/s], wrench applied [N, N m]."""

    k: int
    t: float
    q: tuple[float, ...]
    dq: tuple[float, ...]
    wrench: tuple[float, ...]


def decode_state(payload: bytes, joints: int) -> PlantState:
    m = _map(payload, ("k", "t", "q", "dq", "wrench"), "plant/state")
    return PlantState(
        _step(m["k"]),
        _num(m["t"], "t"),
        _vec(m["q"], joints, "q"),
        _vec(m["dq"], joints, "dq"),
        _vec(m["wrench"], 6, "wrench"),
    )


def encode_ee(k: int, t: float, pos: list[float], quat: list[float]) -> bytes:
    return _pack({"k": k, "t": t, "pos": pos, "quat": quat})


@dataclass(frozen=True)
class EePose:
    """End-effector site pose at step k: pos [m], quat [w, x, y, z], world frame."""

    k: int
    t: float
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]


def decode_ee(payload: bytes) -> EePose:
    m = _map(payload, ("k", "t", "pos", "quat"), "plant/ee")
    p = _vec(m["pos"], 3, "pos")
    q = _vec(m["quat"], 4, "quat")
    return EePose(_step(m["k"]), _num(m["t"], "t"), (p[0], p[1], p[2]), (q[0], q[1], q[2], q[3]))


@dataclass(frozen=True)
class ContactState:
    """Plant, every state period when the arm has surfaces: the surfaces' wrench on the tip's body at step k,
    at the end-effector site, world frame (force [N], torque [N m]); how deep the tip sphere is in each
    surface [m] (negative: its gap), in the configuration's order; how many contacts there are in all
    (links included)."""

    k: int
    t: float
    force: tuple[float, float, float]
    torque: tuple[float, float, float]
    penetration: tuple[float, ...]
    contacts: int


def encode_contact(c: ContactState) -> bytes:
    return _pack(
        {
            "k": c.k,
            "t": c.t,
            "force": list(c.force),
            "torque": list(c.torque),
            "penetration": list(c.penetration),
            "contacts": c.contacts,
        }
    )


def decode_contact(payload: bytes, surfaces: int) -> ContactState:
    m = _map(payload, ("k", "t", "force", "torque", "penetration", "contacts"), "plant/contact")
    f, tq = _vec(m["force"], 3, "force"), _vec(m["torque"], 3, "torque")
    return ContactState(
        _step(m["k"]),
        _num(m["t"], "t"),
        (f[0], f[1], f[2]),
        (tq[0], tq[1], tq[2]),
        _vec(m["penetration"], surfaces, "penetration"),
        _step(m["contacts"], "contacts"),
    )


@dataclass(frozen=True)
class WrenchEstimate:
    """Orchestrator, every estimate period: the external wrench on the arm at the end-effector site estimated
    from the joints' torque sensors at step k (J^-T tau_ext), world frame: force [N], torque [N m]."""

    k: int
    t: float
    force: tuple[float, float, float]
    torque: tuple[float, float, float]


def encode_wrench_estimate(w: WrenchEstimate) -> bytes:
    return _pack({"k": w.k, "t": w.t, "force": list(w.force), "torque": list(w.torque)})


def decode_wrench_estimate(payload: bytes) -> WrenchEstimate:
    m = _map(payload, ("k", "t", "force", "torque"), "orchestrator/wrench_estimate")
    f, tq = _vec(m["force"], 3, "force"), _vec(m["torque"], 3, "torque")
    return WrenchEstimate(_step(m["k"]), _num(m["t"], "t"), (f[0], f[1], f[2]), (tq[0], tq[1], tq[2]))


# --- control-plane maps ----------------------------------------------------------------


def encode_map(obj: dict[str, Any]) -> bytes:
    """Encode a control-plane map (config, status, set request and reply, stats)."""
    return _pack(obj)


def decode_map(payload: bytes, kind: str) -> dict[str, Any]:
    """Decode a control-plane map; field checks are the receiver's."""
    return _str_keyed(_unpack(payload), kind)


SET_FIELDS = ("stiffness", "damping", "q0", "pose", "decoupler")


def decode_set_request(payload: bytes) -> dict[str, Any]:
    """A ``dic set`` request: any subset of stiffness, damping, q0 (lists), pose (the end effector's position
    [m] and optionally its orientation as a world-frame rotation vector [rad]: 3 or 6 numbers; not with q0),
    decoupler (bool); and optionally ``at_k``, the plant step from which on the change may apply (the rows
    of the first posture sampled at or after it carry it; without it, the next rows)."""
    m = _map(payload, (), "set request", optional=(*SET_FIELDS, "at_k"))
    if not set(m) - {"at_k"}:
        raise WireError(f"set request is empty; give one of {list(SET_FIELDS)}")
    if "at_k" in m:
        m["at_k"] = _step(m["at_k"], "at_k")
    if "decoupler" in m and not isinstance(m["decoupler"], bool):
        raise WireError("decoupler must be true or false")
    if "pose" in m and "q0" in m:
        raise WireError("give a pose or q0, not both: each says where the equilibrium goes")
    if "pose" in m and (not isinstance(m["pose"], list) or len(m["pose"]) not in (3, 6)):
        raise WireError("pose must be a list of 3 numbers (x, y, z [m]) or 6 (and rx, ry, rz [rad])")
    for key in ("stiffness", "damping", "q0", "pose"):
        if key in m:
            if not isinstance(m[key], list):
                raise WireError(f"{key} must be a list of numbers")
            m[key] = tuple(_num(v, f"{key}[{i}]") for i, v in enumerate(m[key]))
    return m
