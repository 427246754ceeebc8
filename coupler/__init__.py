"""Pure math of decentralized impedance control (Doyon, Hayward, Pelletier 1994).

No I/O, no clocks, no simulator: functions of arrays returning arrays.
"""

from coupler.impedance import (
    cartesian_inertia,
    critical_damping,
    joint_impedance,
    pd_only_cartesian_stiffness,
)
from coupler.stiffness_fit import fit_stiffness, relative_error

__all__ = [
    "cartesian_inertia",
    "critical_damping",
    "fit_stiffness",
    "joint_impedance",
    "pd_only_cartesian_stiffness",
    "relative_error",
]
