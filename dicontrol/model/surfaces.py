"""Surfaces the arm can touch (``--environment``): their specification, as text and as numbers.

A specification is ``KIND:FIELD=VALUE,...``:

- ``wall:normal=-x,offset=0.52`` is the plane x = 0.52 m (world frame) facing -x, i.e. solid where
  x > 0.52; ``normal`` is one of +x, -x, +y, -y, +z, -z and ``offset`` [m] the plane's coordinate on
  that axis;
- ``table:height=0.3`` is the plane z = 0.3 m facing +z (a wall with normal=+z, offset=height);
- ``box:x=0.5,y=0,z=0.2,sx=0.1,sy=0.1,sz=0.1`` is a box centred at (x, y, z) [m] with edges sx, sy,
  sz [m] along the world axes.

Every kind takes ``stiffness`` [N/m] (omitted: rigid, as stiff as the integrator allows), ``damping``
[N s/m] (default 0) and ``friction`` (Coulomb coefficient [-], default DEFAULT_FRICTION; 0: frictionless). A soft
surface pushes back with ``stiffness * penetration + damping * penetration rate`` along its normal
(dicontrol/model/contact_model.py makes MuJoCo's contact do exactly that). Pure: no MuJoCo here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from dicontrol.common.errors import ConfigError

KINDS = ("wall", "table", "box")
NORMALS = ("+x", "-x", "+y", "-y", "+z", "-z")
MAX_SURFACE_STIFFNESS = 1e7  # [N/m]: beyond, one physics step of a few-kg link spans a large part of its period
MAX_SURFACE_DAMPING = 1e5  # [N s/m]
MAX_OFFSET = 10.0  # [m]: a surface farther than this from the base is a typing error
DEFAULT_FRICTION = 0.3
DEFAULT_TIP_RADIUS = 0.005  # [m]: the sphere at the end-effector site that touches the surfaces
WALL_EXTENT = 4.0  # [m]: a wall or table is drawn and collided as a square slab this wide ...
WALL_THICKNESS = 0.2  # [m]: ... and this thick behind its surface
_FIELDS = {
    "wall": ("normal", "offset"),
    "table": ("height",),
    "box": ("x", "y", "z", "sx", "sy", "sz"),
}
_COMMON = ("stiffness", "damping", "friction")


@dataclass(frozen=True)
class Surface:
    """One surface, in the world frame.

    Attributes:
        kind: ``"wall"``, ``"table"`` or ``"box"``.
        centre: The slab's or box's centre [m], shape (3,).
        size: Its edge lengths along the world axes [m], shape (3,).
        normal: A wall's or table's outward normal, one of NORMALS; None for a box.
        offset: A wall's or table's plane coordinate on the normal's axis [m]; 0 for a box.
        stiffness: Normal stiffness [N/m]; None: rigid.
        damping: Normal damping [N s/m], >= 0.
        friction: Coulomb friction coefficient [-], >= 0.
        text: The specification it was read from (what configurations and recordings carry).
    """

    kind: str
    centre: tuple[float, float, float]
    size: tuple[float, float, float]
    normal: str | None
    offset: float
    stiffness: float | None
    damping: float
    friction: float
    text: str

    @property
    def axis(self) -> int:
        """The normal's axis: 0, 1, 2 for x, y, z (a wall or table, or a box's face: ``facing``)."""
        if self.normal is None:
            raise ValueError("a box has no single normal")
        return "xyz".index(self.normal[1])

    @property
    def sign(self) -> float:
        """+1 or -1: the normal's direction along its axis (a wall or table)."""
        if self.normal is None:
            raise ValueError("a box has no single normal")
        return 1.0 if self.normal[0] == "+" else -1.0

    def normal_vector(self) -> tuple[float, float, float]:
        """The outward unit normal, shape (3,) (a wall or table)."""
        v = [0.0, 0.0, 0.0]
        v[self.axis] = self.sign
        return v[0], v[1], v[2]

    def penetration(self, point: Sequence[float], radius: float) -> float:
        """How deep a sphere of ``radius`` [m] centred at ``point`` [m], shape (3,), is in a wall or table [m]
        (negative: its gap to the surface). Counts from the sphere's surface."""
        return radius - self.sign * (float(point[self.axis]) - self.offset)


def facing(surface: Surface, point: Sequence[float]) -> Surface:
    """A wall or table as it is; a box as its face that ``point`` [m] (outside it) looks at: the same surface
    with that face's outward normal and plane coordinate, so that ``penetration`` measures against it."""
    if surface.normal is not None:
        return surface
    rel = [(float(point[i]) - surface.centre[i]) / (surface.size[i] / 2) for i in range(3)]
    axis = max(range(3), key=lambda i: abs(rel[i]))
    sign = 1.0 if rel[axis] >= 0 else -1.0
    normal = ("+" if sign > 0 else "-") + "xyz"[axis]
    return replace(surface, normal=normal, offset=surface.centre[axis] + sign * surface.size[axis] / 2)


def parse_surface(text: str) -> Surface:
    """Read one ``--environment`` specification (module docstring). Raises ConfigError naming what is wrong."""
    kind, sep, rest = text.strip().partition(":")
    if kind not in KINDS:
        raise ConfigError(
            f"environment {text!r}: unknown kind {kind!r}; valid: {', '.join(KINDS)} "
            f"(e.g. wall:normal=-x,offset=0.52,stiffness=20000,damping=50)"
        )
    valid = (*_FIELDS[kind], *_COMMON)
    fields: dict[str, str] = {}
    for item in rest.split(",") if sep and rest.strip() else []:
        name, eq, value = item.partition("=")
        name, value = name.strip(), value.strip()
        if not eq or not value:
            raise ConfigError(f"environment {text!r}: {item!r} is not FIELD=VALUE")
        if name not in valid:
            raise ConfigError(f"environment {text!r}: {kind} has no field {name!r}; valid: {', '.join(valid)}")
        if name in fields:
            raise ConfigError(f"environment {text!r}: {name} is given twice")
        fields[name] = value
    missing = [f for f in _FIELDS[kind] if f not in fields]
    if missing:
        raise ConfigError(f"environment {text!r}: {kind} needs {', '.join(missing)}")

    def number(name: str, low: float, high: float, strict_low: bool = False) -> float:
        try:
            v = float(fields[name])
        except ValueError:
            raise ConfigError(f"environment {text!r}: {name} must be a number, got {fields[name]!r}") from None
        if not math.isfinite(v) or v > high or v < low or (strict_low and v == low):
            bound = f"({low:g}, {high:g}]" if strict_low else f"[{low:g}, {high:g}]"
            raise ConfigError(f"environment {text!r}: {name} must be in {bound}, got {fields[name]}")
        return v

    stiffness = number("stiffness", 0.0, MAX_SURFACE_STIFFNESS, strict_low=True) if "stiffness" in fields else None
    damping = number("damping", 0.0, MAX_SURFACE_DAMPING) if "damping" in fields else 0.0
    friction = number("friction", 0.0, 10.0) if "friction" in fields else DEFAULT_FRICTION
    if kind == "box":
        centre = tuple(number(c, -MAX_OFFSET, MAX_OFFSET) for c in ("x", "y", "z"))
        size = tuple(number(s, 0.0, 2 * MAX_OFFSET, strict_low=True) for s in ("sx", "sy", "sz"))
        return Surface(
            kind,
            (centre[0], centre[1], centre[2]),
            (size[0], size[1], size[2]),
            None,
            0.0,
            stiffness,
            damping,
            friction,
            text.strip(),
        )
    if kind == "table":
        normal, offset = "+z", number("height", -MAX_OFFSET, MAX_OFFSET)
    else:
        normal = fields["normal"]
        if normal in ("x", "y", "z"):
            normal = "+" + normal
        if normal not in NORMALS:
            raise ConfigError(f"environment {text!r}: normal must be one of {', '.join(NORMALS)}, got {normal!r}")
        offset = number("offset", -MAX_OFFSET, MAX_OFFSET)
    axis, sign = "xyz".index(normal[1]), 1.0 if normal[0] == "+" else -1.0
    centre3 = [0.0, 0.0, 0.0]
    centre3[axis] = offset - sign * WALL_THICKNESS / 2  # the slab lies behind the surface
    size3 = [WALL_EXTENT, WALL_EXTENT, WALL_EXTENT]
    size3[axis] = WALL_THICKNESS
    return Surface(
        kind,
        (centre3[0], centre3[1], centre3[2]),
        (size3[0], size3[1], size3[2]),
        normal,
        offset,
        stiffness,
        damping,
        friction,
        text.strip(),
    )


def parse_surfaces(texts: tuple[str, ...] | list[str]) -> tuple[Surface, ...]:
    """Every specification of a configuration, in order (ConfigError on the first bad one)."""
    if not isinstance(texts, list | tuple) or not all(isinstance(t, str) for t in texts):
        raise ConfigError(f"environment must be a list of specifications (text), got {texts!r}")
    return tuple(parse_surface(t) for t in texts)
