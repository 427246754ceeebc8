"""The paper's 2-joint closed form (eqs. 31-37), derived again.

With joint inertias I1, I2 (products of inertia neglected), J = [[j11, j12],
[j21, j22]] and Z_c = diag(z_x, z_y), z = B s + K, the decoupled system
gives X/F = (J^-T diag(I) J^-1 s^2 + Z_c)^-1. Multiplying out:

    Den      = a s^4 + (b1 Bx + b2 By) s^3 + (b1 Kx + b2 Ky + c Bx By) s^2
               + c (Kx By + Ky Bx) s + c Kx Ky                        (eq. 31)
    dx/dFx   = (b1 s^2 + c By s + c Ky) / Den                         (eq. 32)
    dx/dFy   = d s^2 / Den = dy/dFx                                   (eqs. 33, 34)
    dy/dFy   = (b2 s^2 + c Bx s + c Kx) / Den                         (eq. 35)

    a = I1 I2, b1 = I1 j12^2 + I2 j11^2, b2 = I1 j22^2 + I2 j21^2,
    c = (j11 j22 - j12 j21)^2, d = I1 j12 j22 + I2 j11 j21,

using b1 b2 - d^2 = a c. The paper's text prints eq. 32 twice; the second
copy is eq. 33 above. The sign of d is for X/F as a compliance (a force
along y pushes x by +d s^2/Den); tests check it against J A^-1 J^T.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class TwoJointCoefficients(NamedTuple):
    """a [kg^2 m^4], b1, b2, d [kg m^2 * m^2], c [m^4] of eqs. 31-35."""

    a: float
    b1: float
    b2: float
    c: float
    d: float


def two_joint_coefficients(J: np.ndarray, I1: float, I2: float) -> TwoJointCoefficients:
    """Coefficients of eqs. 31-35 for a 2x2 Jacobian and joint inertias I1, I2 [kg m^2]."""
    (j11, j12), (j21, j22) = np.asarray(J, dtype=float)
    return TwoJointCoefficients(
        a=I1 * I2,
        b1=I1 * j12**2 + I2 * j11**2,
        b2=I1 * j22**2 + I2 * j21**2,
        c=(j11 * j22 - j12 * j21) ** 2,
        d=I1 * j12 * j22 + I2 * j11 * j21,
    )


def two_joint_compliance(
    s: complex, co: TwoJointCoefficients, Kx: float, Ky: float, Bx: float, By: float
) -> np.ndarray:
    """X/F(s) from eqs. 31-35, shape (2, 2)."""
    a, b1, b2, c, d = co
    den = (
        a * s**4
        + (b1 * Bx + b2 * By) * s**3
        + (b1 * Kx + b2 * Ky + c * Bx * By) * s**2
        + c * (Kx * By + Ky * Bx) * s
        + c * Kx * Ky
    )
    xx = (b1 * s**2 + c * By * s + c * Ky) / den
    xy = d * s**2 / den
    yy = (b2 * s**2 + c * Bx * s + c * Kx) / den
    return np.array([[xx, xy], [xy, yy]])


def two_joint_final_values(Kx: float, Ky: float) -> np.ndarray:
    """Steady-state compliance (eqs. 36-37): diag(1/Kx, 1/Ky), no cross coupling."""
    return np.diag([1.0 / Kx, 1.0 / Ky])
