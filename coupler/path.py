"""Equilibrium paths for gain scheduling along a motion: pure functions of time."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SHAPES = ("line", "circle")


def path_offset(shape: str, t: float, amplitude: float, period: float, start: float) -> np.ndarray:
    """Offset [m] of the equilibrium in the first two task coordinates at time t [s], shape (2,).

    ``line``: along the first coordinate, out to ``amplitude`` and back once per
    ``period`` (a raised cosine, so velocity is continuous). ``circle``: a full
    circle of radius ``amplitude`` per ``period`` through the start point, its
    angle following the same raised cosine so that it starts and stops at rest.
    Zero before ``start``.
    """
    if shape not in SHAPES:
        raise ValueError(f"unknown path shape {shape!r}; valid: {', '.join(SHAPES)}")
    if t <= start:
        return np.zeros(2)
    s = min((t - start) / period, 1.0)
    ramp = (
        0.5 * (1.0 - math.cos(2.0 * math.pi * s)) if shape == "line" else s - math.sin(2 * math.pi * s) / (2 * math.pi)
    )
    if shape == "line":
        return np.array([amplitude * ramp, 0.0])
    angle = 2.0 * math.pi * ramp
    return np.array([amplitude * (math.cos(angle) - 1.0), amplitude * math.sin(angle)])


@dataclass(frozen=True)
class PathSpec:
    """A path of the equilibrium: shape, size [m], duration [s], start time [s], velocity feed-forward."""

    shape: str
    amplitude_m: float
    period_s: float
    start_s: float
    feedforward: bool = True

    def offset(self, t: float) -> np.ndarray:
        """Offset [m] of the first two task coordinates at time t [s], shape (2,)."""
        return path_offset(self.shape, t, self.amplitude_m, self.period_s, self.start_s)
