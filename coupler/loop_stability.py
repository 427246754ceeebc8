"""Stability of the linearized distributed loop, for either split: the monodromy's spectral radius.

The loop is periodic over one decoupler period (R control steps); coupler.delay_margin gives its R
one-step maps where each joint's PD runs in its agent, coupler.drive_delay_margin where it runs in the
joint's drive. Their product is the monodromy matrix: the loop is stable iff its spectral radius is
below 1.
"""

from __future__ import annotations

import numpy as np

from coupler.delay_margin import LinearArm, Loop, step_matrices
from coupler.drive_delay_margin import drive_step_matrices


def one_step_maps(arm: LinearArm, loop: Loop) -> list[np.ndarray]:
    """The R one-step state maps of one decoupler period, for the split ``loop.pd_loop`` names."""
    return drive_step_matrices(arm, loop) if loop.pd_loop == "drive" else step_matrices(arm, loop)


def spectral_radius(arm: LinearArm, loop: Loop) -> float:
    """Spectral radius of the monodromy over one decoupler period; the loop is stable iff it is < 1."""
    mats = one_step_maps(arm, loop)
    phi = np.eye(mats[0].shape[0])
    for A in mats:
        phi = A @ phi
    return float(np.max(np.abs(np.linalg.eigvals(phi))))


def growth_rate_per_s(arm: LinearArm, loop: Loop) -> float:
    """Exponential growth rate [1/s] of the slowest-decaying mode: ln(radius) / (R T); > 0 is unstable."""
    return float(np.log(spectral_radius(arm, loop)) / (loop.decoupler_period * loop.dt))
