"""How coupled a joint impedance is: the quantity redundancy can minimize (section 2)."""

from __future__ import annotations

import numpy as np


def coupling_index(Z_theta: np.ndarray) -> float:
    """Normalized off-diagonal size of a joint impedance: ||offdiag(Z)||_F / ||Z||_F, in [0, 1).

    0 means a diagonal Z_theta: PD loops alone give the programmed Cartesian
    impedance, and the decoupler has nothing to add.
    """
    Z = np.asarray(Z_theta, dtype=float)
    off = Z - np.diag(np.diag(Z))
    return float(np.linalg.norm(off) / np.linalg.norm(Z))
