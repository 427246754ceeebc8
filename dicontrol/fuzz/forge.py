"""Forged messages for the fuzzing campaign: seeded, each one a message every receiver must refuse.

Pure: no bus, no clock. A ``Forged`` message says where it goes, what is wrong with it and which
parts must refuse and count it (and under which key). Kinds are the keys a part listens on
(sense, cmd or drive, angle, basis_angle, gains, wrench, set) and those a client reads (state, ee);
flaws are what makes each one invalid:

- ``garbage``, ``truncated``, ``bitflip``: bytes, kept only when the wire decoder refuses them
  (decoded with every bound lifted, so a part's own bounds cannot make it refuse less);
- ``version``, ``arity``, ``field``, ``bound``: a well-formed message with one rule broken
  (another protocol version, an element too many or missing, a field of the wrong type or not
  finite, a value beyond its bound);
- ``stamp``: a sense whose stamp is not its step; ``attachment``: a valid payload whose step
  stamp is not 8 bytes or is beyond the largest step; ``ahead``: a step no plant can have reached;
- ``foreign``: a key of a joint this arm does not have (counted under the wildcard key).

``state`` and ``ee`` (the plant's public keys) are what clients read: the campaign's own
SystemClient must refuse and count those.

A message a part cannot tell from a real one (valid, plausible step) is never forged: on the
insecure profile anyone may send those, and the secure profile's access rules are what refuse them.
"""

from __future__ import annotations

import math
import random
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import msgpack

from dicontrol.common.errors import WireError
from dicontrol.protocol.keys import Keys
from dicontrol.protocol.wire import (
    MAX_STEP,
    PROTOCOL_VERSION,
    decode_angle,
    decode_command,
    decode_drive,
    decode_ee,
    decode_external_torque,
    decode_gains,
    decode_sense,
    decode_set_request,
    decode_state,
    decode_wrench,
)

KINDS = ("sense", "cmd", "angle", "basis_angle", "gains", "wrench", "set", "state", "ee", "drive", "external_torque")
# What the parts listen on; state and ee are what clients read (a SystemClient counts them). The plant
# listens on cmd with --pd-loop agent, on drive with --pd-loop drive.
PART_KINDS = ("sense", "cmd", "angle", "basis_angle", "gains", "wrench", "set", "external_torque")
DRIVE_PART_KINDS = ("sense", "drive", "angle", "basis_angle", "gains", "wrench", "set", "external_torque")


def kinds_for(pd_loop: str, clients: bool = True) -> tuple[str, ...]:
    """The kinds a campaign forges for an arm whose PD loops run in ``pd_loop`` (with its client's, or not)."""
    parts = DRIVE_PART_KINDS if pd_loop == "drive" else PART_KINDS
    return (*parts, "state", "ee") if clients else parts


FLAWS = (
    "garbage",
    "truncated",
    "bitflip",
    "version",
    "arity",
    "field",
    "bound",
    "stamp",
    "attachment",
    "ahead",
    "foreign",
)
VECTORS = ("force", "torque", "q", "dq", "wrench", "pos", "quat", "q_d", "dq_d")  # map fields that are lists
FAR_AHEAD = 2**40  # steps: 35 years at 1 kHz, yet a valid step (< MAX_STEP)
NOT_A_NUMBER: tuple[Any, ...] = (math.nan, math.inf, -math.inf, "1.0", None, [], {}, True, b"\x00")
NOT_A_STEP: tuple[Any, ...] = (-1, MAX_STEP, 2**64 - 1, 1.5, True, "7", None, math.nan)
NOT_THE_VERSION: tuple[Any, ...] = (
    PROTOCOL_VERSION - 1,
    PROTOCOL_VERSION + 1,
    0,
    -1,
    True,
    float(PROTOCOL_VERSION),
    str(PROTOCOL_VERSION),
    None,
    2**40,
)


@dataclass(frozen=True)
class Forged:
    """One forged message.

    Attributes:
        key: The exact key it is put on, or queried (``set``).
        payload: Its bytes.
        attachment: The raw attachment (an 8-byte step stamp, or a malformed one), or None.
        kind: One of KINDS.
        flaw: One of FLAWS.
        counted_by: (part, key) pairs: each of these parts must refuse it and count it under that key.
    """

    key: str
    payload: bytes
    attachment: bytes | None
    kind: str
    flaw: str
    counted_by: tuple[tuple[str, str], ...]


def _pack(obj: Any) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


def _stamp(k: int) -> bytes:
    return k.to_bytes(8, "little")


class Forger:
    """Forges messages for one arm of ``joints`` joints, reproducibly from ``seed``."""

    def __init__(self, arm: str, joints: int, seed: int) -> None:
        self.keys, self.n, self.rng = Keys(arm), joints, random.Random(seed)

    # --- well-formed bases (valid payloads, plausible values) -----------------------------

    def _k(self) -> int:
        return self.rng.randrange(0, 2**20)

    def _f(self) -> float:
        return self.rng.uniform(-1.0, 1.0)

    def _base(self, kind: str, joint: int) -> Any:
        k = self._k()
        if kind == "sense":
            return [PROTOCOL_VERSION, k, k / 1000, self._f(), self._f(), self._f(), False]
        if kind == "cmd":
            return [PROTOCOL_VERSION, k, k / 1000, self._f()]
        if kind == "drive":
            return [PROTOCOL_VERSION, k, k / 1000, self._f(), self._f(), abs(self._f()), abs(self._f()), self._f()]
        if kind in ("angle", "basis_angle"):
            return [PROTOCOL_VERSION, k, k / 1000, self._f(), self._f(), self._f()]
        if kind == "external_torque":
            return [PROTOCOL_VERSION, k, k / 1000, self._f(), self._f()]
        if kind == "gains":
            row = [0.0] * self.n
            return {
                "v": PROTOCOL_VERSION,
                "version": 1 + self.rng.randrange(100),
                "k_apply": k,
                "t_apply": k / 1000,
                "joint": joint,
                "stiffness_row": [abs(self._f()) for _ in row],
                "damping_row": [0.1] * self.n,
                "q_d": [self._f() for _ in row],
                "decoupler": True,
                "dq_d": list(row),
                "inertia_row": list(row),
                "set_count": 0,
            }
        if kind == "wrench":
            return {"force": [0.0, 0.0, 0.0], "torque": [0.0, 0.0, 0.0]}
        if kind == "state":
            return {
                "k": k,
                "t": k / 1000,
                "q": [self._f() for _ in range(self.n)],
                "dq": [self._f() for _ in range(self.n)],
                "wrench": [0.0] * 6,
            }
        if kind == "ee":
            return {"k": k, "t": k / 1000, "pos": [self._f() for _ in range(3)], "quat": [1.0, 0.0, 0.0, 0.0]}
        return {"decoupler": True}  # set

    # --- who must refuse what ----------------------------------------------------------------

    def _receivers(self, kind: str, joint: int, flaw: str) -> tuple[tuple[str, str], ...]:
        keys = self.keys
        if kind == "sense":
            return ((f"agent{joint}", keys.sense(joint)),)
        if kind == "cmd":
            return (("plant", keys.cmd("*") if flaw == "foreign" else keys.cmd(joint)),)
        if kind == "drive":
            return (("plant", keys.drive("*") if flaw == "foreign" else keys.drive(joint)),)
        if kind == "angle":  # the peers (a step far ahead too: they know the plant's step)
            return tuple((f"agent{a}", keys.angle(joint)) for a in range(self.n) if a != joint)
        if kind == "basis_angle":  # the orchestrator: a foreign joint's under its wildcard. A step far ahead it
            # cannot tell from a real one (it keeps at most MAX_PENDING_BASES such steps): never forged.
            return (("orchestrator", keys.basis_angle("*") if flaw == "foreign" else keys.basis_angle(joint)),)
        if kind == "gains":
            return ((f"agent{joint}", keys.gains(joint)),)
        if kind == "external_torque":  # the orchestrator: a foreign joint's under its wildcard
            return (("orchestrator", keys.external_torque("*") if flaw == "foreign" else keys.external_torque(joint)),)
        if kind == "wrench":
            return (("plant", keys.plant_wrench),)
        if kind in ("state", "ee"):
            return (("client", keys.plant_state if kind == "state" else keys.plant_ee),)
        return (("orchestrator", keys.set_request),)

    def _key(self, kind: str, joint: int, flaw: str) -> str:
        keys = self.keys
        if kind == "wrench":
            return keys.plant_wrench
        if kind == "set":
            return keys.set_request
        if kind in ("state", "ee"):
            return keys.plant_state if kind == "state" else keys.plant_ee
        if flaw == "foreign":
            other = self.rng.choice([str(self.n + self.rng.randrange(8)), "x", "-1", "01"])
            return {
                "cmd": keys.cmd,
                "drive": keys.drive,
                "basis_angle": keys.basis_angle,
                "external_torque": keys.external_torque,
            }[kind](other)
        return {
            "sense": keys.sense,
            "cmd": keys.cmd,
            "drive": keys.drive,
            "angle": keys.angle,
            "basis_angle": keys.basis_angle,
            "gains": keys.gains,
            "external_torque": keys.external_torque,
        }[kind](joint)

    def flaws_of(self, kind: str) -> tuple[str, ...]:
        """The flaws that make sense for ``kind``."""
        common = ("garbage", "truncated", "bitflip", "field")
        return {
            "sense": (*common, "version", "arity", "stamp", "attachment"),
            "cmd": (*common, "version", "arity", "bound", "attachment", "ahead", "foreign"),
            "drive": (*common, "version", "arity", "bound", "stamp", "attachment", "ahead", "foreign"),
            "angle": (*common, "version", "arity", "attachment", "ahead"),
            "basis_angle": (*common, "version", "arity", "attachment", "foreign"),
            "external_torque": (*common, "version", "arity", "attachment", "ahead", "foreign"),
            "gains": (*common, "version", "arity", "bound", "attachment", "ahead"),
            "wrench": (*common, "arity", "bound", "attachment"),
            "set": (*common, "arity", "bound"),
            "state": (*common, "arity", "attachment"),
            "ee": (*common, "arity", "attachment"),
        }[kind]

    # --- the flaws ---------------------------------------------------------------------------

    def _refused_by_decoder(self, kind: str, joint: int, payload: bytes) -> bool:
        """Whether the wire decoder refuses ``payload`` with every bound lifted (then every receiver does)."""
        inf = math.inf
        try:
            if kind == "sense":
                decode_sense(payload)
            elif kind == "cmd":
                decode_command(payload, inf)
            elif kind == "drive":
                decode_drive(payload, inf, inf)
            elif kind in ("angle", "basis_angle"):
                decode_angle(payload)
            elif kind == "external_torque":
                decode_external_torque(payload)
            elif kind == "gains":
                decode_gains(payload, self.n, joint, inf)
            elif kind == "wrench":
                decode_wrench(payload, inf, inf)
            elif kind == "state":
                decode_state(payload, self.n)
            elif kind == "ee":
                decode_ee(payload)
            else:
                decode_set_request(payload)
        except WireError:
            return True
        return False

    def _bytes_flaw(self, kind: str, joint: int, flaw: str) -> bytes | None:
        rng = self.rng
        if flaw == "garbage":
            payload = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 80)))
        else:
            valid = _pack(self._base(kind, joint))
            if flaw == "truncated":
                payload = valid[: rng.randrange(0, len(valid))]
            else:  # bitflip
                b = bytearray(valid)
                for _ in range(rng.randrange(1, 4)):
                    b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
                payload = bytes(b)
        return payload if self._refused_by_decoder(kind, joint, payload) else None

    def _structured_flaw(self, kind: str, joint: int, flaw: str) -> Any:
        rng = self.rng
        obj = self._base(kind, joint)
        if isinstance(obj, list):  # hot-path arrays: [version, k, t, ...]
            if flaw == "version":
                obj[0] = rng.choice(NOT_THE_VERSION)
            elif flaw == "arity":
                obj = obj[:-1] if rng.random() < 0.5 else [*obj, 0.0]
            elif flaw == "field":
                i = rng.randrange(1, len(obj))
                if kind == "sense" and i == 6:
                    obj[i] = rng.choice((0, 1, None, "true", 0.0))  # brake: a boolean only
                else:
                    obj[i] = rng.choice(NOT_A_STEP) if i == 1 else rng.choice(NOT_A_NUMBER)
            elif flaw == "bound" and kind == "drive":  # a torque beyond any bound, a negative gain, a wild set-point
                i, value = rng.choice(((7, 1e9), (7, -1e300), (5, -1.0), (6, -5.0), (5, 1e7), (3, 1e4), (4, -1e4)))
                obj[i] = value
            elif flaw == "bound":  # cmd: beyond ten times any actuator's limit
                obj[3] = rng.choice((1e9, -1e9, 1e300))
            elif flaw == "ahead":
                obj[1] = FAR_AHEAD + rng.randrange(2**20)
            return obj
        fields = list(obj)
        if flaw == "version":
            obj["v"] = rng.choice(NOT_THE_VERSION)
        elif flaw == "arity":
            if rng.random() < 0.5 and len(fields) > 1 or kind == "set":
                if kind == "set":
                    obj = rng.choice(({}, {"stiffnes": [1.0]}, {"decoupler": True, "q1": [0.0]}))
                else:
                    del obj[rng.choice(fields)]
            else:
                obj["extra"] = 1
        elif flaw == "field":
            name = rng.choice(fields)
            if kind == "set":
                obj = rng.choice(
                    (
                        {"stiffness": "stiff"},
                        {"damping": [math.nan]},
                        {"q0": [None]},
                        {"decoupler": 1},
                        {"decoupler": "yes"},
                    )
                )
            elif name in VECTORS or name.endswith("_row"):
                vec = list(obj[name])
                if rng.random() < 0.3:
                    obj[name] = vec[:-1] if vec and rng.random() < 0.5 else [*vec, 0.0]
                else:
                    vec[rng.randrange(len(vec))] = rng.choice(NOT_A_NUMBER)
                    obj[name] = vec
            elif name in ("v", "version", "k_apply", "set_count", "k"):
                obj[name] = rng.choice(NOT_A_STEP)
            elif name == "joint":
                obj[name] = rng.choice(((joint + 1) % (self.n + 1) or self.n, -1, True, "0", None))
            elif name == "decoupler":
                obj[name] = rng.choice((1, 0, None, "true"))
            else:  # t_apply, t
                obj[name] = rng.choice(NOT_A_NUMBER)
        elif flaw == "bound":
            if kind == "wrench":
                obj[rng.choice(("force", "torque"))][rng.randrange(3)] = rng.choice((1e7, -1e7))
            elif kind == "gains":
                row = rng.choice(("stiffness_row", "damping_row", "inertia_row"))
                if rng.random() < 0.5:
                    obj[row][rng.randrange(self.n)] = 1e7  # beyond MAX_GAIN
                else:
                    obj[row][joint] = -1.0  # a negative diagonal
            else:  # set: a negative stiffness, or one too many coordinates
                obj = rng.choice(({"stiffness": [-1.0] * 8}, {"stiffness": [-100.0]}, {"damping": [-1.0]}))
        elif flaw == "ahead":  # gains
            obj["k_apply"] = FAR_AHEAD + rng.randrange(2**20)
        return obj

    def forge(self, kind: str, joint: int, flaw: str) -> Forged:
        """One message of ``kind`` (for ``joint``) with ``flaw``."""
        rng = self.rng
        attachment: bytes | None = None
        if flaw in ("garbage", "truncated", "bitflip"):
            while (payload := self._bytes_flaw(kind, joint, flaw)) is None:
                pass
        elif flaw in ("stamp", "attachment"):
            obj = self._base(kind, joint)
            payload = _pack(obj)
            k = obj[1] if isinstance(obj, list) else self._k()
            if flaw == "stamp":  # sense, drive: a stamp that is not the payload's step (a drive's after it)
                attachment = _stamp(k + 1 + rng.randrange(1000))
            else:
                attachment = rng.choice(
                    (bytes(rng.randrange(1, 8)), bytes(rng.randrange(9, 17)), _stamp(MAX_STEP + rng.randrange(2**20)))
                )
        else:
            obj = self._structured_flaw(kind, joint, flaw)
            payload = _pack(obj)
            if kind in ("cmd", "drive", "angle") and flaw == "ahead":
                attachment = _stamp(obj[1])
        if attachment is None and kind not in ("wrench", "set") and rng.random() < 0.5:
            attachment = _stamp(self._k())  # stamped like a part's message, or not, like a tool's
        return Forged(self._key(kind, joint, flaw), payload, attachment, kind, flaw, self._receivers(kind, joint, flaw))

    def campaign(self, count: int, kinds: tuple[str, ...] = (*PART_KINDS, "state", "ee")) -> Iterator[Forged]:
        """``count`` messages: a kind (of ``kinds``), a joint and one of its flaws drawn uniformly for each."""
        for _ in range(count):
            kind = self.rng.choice(kinds)
            joint = self.rng.randrange(self.n)
            yield self.forge(kind, joint, self.rng.choice(self.flaws_of(kind)))


def expected_refusals(messages: Iterable[Forged]) -> Counter[tuple[str, str]]:
    """How many refusals each (part, key) must count for ``messages``."""
    return Counter(pk for m in messages for pk in m.counted_by)
