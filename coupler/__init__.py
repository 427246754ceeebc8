"""Pure math of decentralized impedance control (Doyon, Hayward, Pelletier 1994).

No I/O, no clocks, no simulator: functions of arrays returning arrays.
"""

from coupler.impedance import (
    cartesian_inertia,
    critical_damping,
    joint_impedance,
    pd_only_cartesian_stiffness,
    tip_stiffness,
)
from coupler.redundancy import coupling_index, nullspace_impedance, nullspace_projector
from coupler.stiffness_fit import fit_stiffness, relative_error, scaled_compliance_error
from coupler.task_space import TaskSpace

__all__ = [
    "TaskSpace",
    "cartesian_inertia",
    "coupling_index",
    "critical_damping",
    "fit_stiffness",
    "joint_impedance",
    "nullspace_impedance",
    "nullspace_projector",
    "pd_only_cartesian_stiffness",
    "relative_error",
    "scaled_compliance_error",
    "tip_stiffness",
]
