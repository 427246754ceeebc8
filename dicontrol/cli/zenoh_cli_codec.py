"""zenoh-cli's ``dic`` codec (entry points in pyproject.toml): ``zenoh --decoder dic subscribe -k 'dic/**'``
prints every dic message as one line of JSON; ``zenoh --encoder dic put -k dic/<arm>/plant/wrench -v JSON``
pushes the arm (also ``orchestrator/set``), checked by the same validating decoders the parts use."""

from __future__ import annotations

import json
from typing import Any

from dicontrol.common.errors import WireError
from dicontrol.protocol import wire
from dicontrol.protocol.wire_view import kind_of, view

ENCODABLE = ("plant/wrench", "orchestrator/set")


def decode(key: Any, payload: bytes) -> str:
    """One line of JSON: the message as its kind's decoder reads it, or why it refuses it."""
    return json.dumps(view(str(key), payload), separators=(", ", ": "))


def encode(key: Any, value: str) -> bytes:
    """The msgpack payload of a JSON value for ``plant/wrench`` ({"force": [N]*3, "torque": [N m]*3}) or
    ``orchestrator/set`` ({"stiffness": [...], "damping": [...], "q0": [...], "decoupler": bool}, any subset);
    ValueError with the reason for anything else or anything the parts would refuse."""
    where = kind_of(str(key))
    if where is None or where[1] not in ENCODABLE:
        raise ValueError(f"the dic encoder writes dic/<arm>/{' or '.join(ENCODABLE)}, not {key}")
    try:
        obj = json.loads(value)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not JSON: {exc}") from None
    if not isinstance(obj, dict):
        raise ValueError(f"{where[1]} is a JSON object, not {type(obj).__name__}")
    payload = wire.encode_map(obj)
    try:
        if where[1] == "plant/wrench":
            wire.decode_wrench(payload, float("inf"), float("inf"))
        else:
            wire.decode_set_request(payload)
    except WireError as exc:
        raise ValueError(f"{where[1]}: {exc}") from None
    return payload
