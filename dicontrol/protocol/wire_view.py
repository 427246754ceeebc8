"""Every dic message as plain data, for people and for tools (zenoh-cli's ``dic`` decoder): ``view(key, payload)``.

The key names the message's kind (docs/wire.md); the payload goes through that kind's validating decoder
with a viewer's bounds (wide: a viewer shows what was sent, each receiver applies its own), and a message
the decoder refuses is shown with the reason and its bytes in base64, never dropped.
"""

from __future__ import annotations

import base64
import dataclasses
import re
from typing import Any

import msgpack

from dicontrol.common.errors import WireError
from dicontrol.protocol import wire

VIEW_BOUND = 1e12  # [N m], [N]: a viewer's bound on torques, forces and gains (the receivers apply their own)
_KEY = re.compile(r"dic/(?P<arm>[^/]+)/(?P<rest>.+)")


def kind_of(key: str) -> tuple[str, str, int | None] | None:
    """(arm, kind, joint) of a dic key, e.g. ("arm", "sense", 0) for ``dic/arm/joint/0/sense``; None for others."""
    m = _KEY.fullmatch(str(key))
    if m is None:
        return None
    arm, parts = m["arm"], m["rest"].split("/")
    if len(parts) == 3 and parts[0] == "joint" and parts[1].isdigit():
        return arm, parts[2], int(parts[1])
    if parts[0] in ("stats", "log", "alive") and len(parts) >= 2:
        return arm, parts[0] if parts[-1] != "final" else "final_stats", None
    return arm, "/".join(parts), None


def _raw_len(payload: bytes, field: str) -> int:
    """The length of a map's list field before validation (to tell the decoder the arm's joint count)."""
    try:
        value = msgpack.unpackb(payload, raw=False).get(field)
    except Exception:  # the decoder gives the reason
        return 0
    return len(value) if isinstance(value, list) else 0


def _is_reply(payload: bytes) -> bool:
    try:
        obj = msgpack.unpackb(payload, raw=False)
    except Exception:
        return False
    return isinstance(obj, dict) and "ok" in obj


def _decode(kind: str, joint: int | None, payload: bytes) -> Any:
    if joint is not None:
        if kind == "sense":
            return wire.decode_sense(payload)
        if kind == "cmd":
            return wire.decode_command(payload, VIEW_BOUND)
        if kind == "drive":
            return wire.decode_drive(payload, VIEW_BOUND, VIEW_BOUND)
        if kind in ("angle", "basis_angle"):
            return wire.decode_angle(payload)
        if kind == "gains":
            return wire.decode_gains(payload, _raw_len(payload, "stiffness_row"), joint, VIEW_BOUND)
        if kind == "external_torque":
            return wire.decode_external_torque(payload)
    elif kind == "plant/state":
        return wire.decode_state(payload, _raw_len(payload, "q"))
    elif kind == "plant/ee":
        return wire.decode_ee(payload)
    elif kind == "plant/wrench":  # a step only where the push names one
        w = wire.decode_wrench(payload, VIEW_BOUND, VIEW_BOUND)
        return {"force": list(w.force), "torque": list(w.torque), **({} if w.k is None else {"k": w.k})}
    elif kind == "plant/step_limit":
        return wire.decode_step_limit(payload)
    elif kind == "plant/contact":
        return wire.decode_contact(payload, _raw_len(payload, "penetration"))
    elif kind == "orchestrator/wrench_estimate":
        return wire.decode_wrench_estimate(payload)
    elif kind == "orchestrator/set":  # the query's request, or the orchestrator's reply {ok, ...}
        reply = _is_reply(payload)
        return wire.decode_map(payload, "set reply") if reply else wire.decode_set_request(payload)
    elif kind in ("plant/status", "config", "stats", "final_stats", "log"):
        return wire.decode_map(payload, kind)
    raise WireError(f"{kind!r} is not a kind of dic message (docs/wire.md)")


def _plain(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, bytes):
        return base64.b64encode(obj).decode()
    return obj


def view(key: str, payload: bytes) -> dict[str, Any]:
    """``{"key", "kind", "joint"?, "message": {...}}``, or ``{"key", "kind", "refused": reason, "base64": ...}``
    for a payload its kind's decoder refuses (or a key that is not dic's)."""
    where = kind_of(key)
    out: dict[str, Any] = {"key": str(key)}
    if where is None:
        return {**out, "refused": "not a dic key (dic/<arm>/...)", "base64": base64.b64encode(payload).decode()}
    _, kind, joint = where
    out["kind"] = kind
    if joint is not None:
        out["joint"] = joint
    try:
        out["message"] = _plain(_decode(kind, joint, payload))
    except WireError as exc:
        out.update(refused=str(exc), base64=base64.b64encode(payload).decode())
    return out
