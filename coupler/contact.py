"""A surface pressed by the arm's tip: the steady force, the arm's stiffness along the surface's normal, and
the surface in joint space for the delay-margin model.

The tip (a sphere at the end-effector site) presses a surface of normal stiffness k_w [N/m] (None: rigid)
with its equilibrium ``depth`` behind it. Frictionless, the tip is free along the surface and the arm is a
spring of stiffness K (the task stiffness of the coordinates a tip force loads) between its equilibrium and
the surface, so along the normal n it is a spring k_n = 1 / (K^-1)_nn in series with the surface (friction
holding the tip along the surface: k_n = the Schur complement of the rotations, K_nn - K_nr K_rr^-1 K_rn):

    F = k_n k_w / (k_n + k_w) depth  (rigid: k_n depth),   penetration = F / k_w.

With the decoupler K = K_x (k_n = K_x along the normal's axis, stuck or not); without it, the PD loops
alone, K = (J_L diag(K_theta)^-1 J_L^T)^-1 (coupler.impedance.pd_only_cartesian_stiffness). Linear theory:
at a depth of centimetres the arm's own large-displacement error (section 4, eq. 41) adds about 1 % per cm
unless the orchestrator corrects it (``--stiffness-correction``).
"""

from __future__ import annotations

import numpy as np


def normal_stiffness(
    stiffness: np.ndarray, loadable: tuple[str, ...], normal: np.ndarray, stuck: bool = False
) -> tuple[float, np.ndarray]:
    """The arm's stiffness [N/m] along a surface's ``normal`` (a world axis, shape (3,)) for a force at its tip,
    and the tangential force [N] per metre of normal displacement that friction must then hold.

    Args:
        stiffness: Task stiffness of the loadable coordinates ``loadable`` [N/m, N m/rad], shape (l, l).
        loadable: Their names (x, y, z, rx, ry, rz, phi), shape (l,).
        normal: The surface's unit normal, along a world axis.
        stuck: Whether friction holds the tip along the surface (stick: the tangential translations are
            fixed, the tip free to turn); otherwise it slides freely (frictionless).

    Returns:
        (k_n, tangential): k_n the Schur complement of the free coordinates, K_nn - K_nf K_ff^-1 K_fn
        (frictionless: 1 / (K^-1)_nn); ``tangential`` [N/m], shape (3,), world frame, zero when sliding.

    Raises ValueError if the task does not load the normal (a planar arm pressed out of its plane).
    """
    axis = int(np.argmax(np.abs(normal)))
    name = "xyz"[axis]
    if name not in loadable:
        raise ValueError(f"the task ({', '.join(loadable)}) does not load a force along {name}")
    K = np.asarray(stiffness, dtype=float)
    i_n = loadable.index(name)
    translations = [i for i, c in enumerate(loadable) if c in ("x", "y", "z") and i != i_n]
    free = [i for i in range(len(loadable)) if i != i_n and not (stuck and i in translations)]
    k_nf = K[i_n, free]
    k_n = float(K[i_n, i_n] - (k_nf @ np.linalg.solve(K[np.ix_(free, free)], K[free, i_n]) if free else 0.0))
    tangential = np.zeros(3)
    if stuck and translations:
        held = np.array(translations)
        ratio = K[held, i_n] - (
            K[np.ix_(held, np.array(free))] @ np.linalg.solve(K[np.ix_(free, free)], K[free, i_n]) if free else 0.0
        )
        for i, r in zip(held, ratio, strict=True):
            tangential["xyz".index(loadable[i])] = float(r)
    return k_n, tangential


def contact_force(k_arm: float, k_surface: float | None, depth: float) -> tuple[float, float]:
    """Steady force [N] and penetration [m] of a tip of stiffness k_arm [N/m] whose equilibrium is ``depth``
    [m] behind a surface of stiffness k_surface [N/m] (None: rigid, no penetration)."""
    if k_surface is None:
        return k_arm * depth, 0.0
    force = k_arm * k_surface / (k_arm + k_surface) * depth
    return force, force / k_surface


def contact_joint_impedance(
    J_point: np.ndarray,
    normal: np.ndarray,
    k_surface: float,
    b_surface: float,
    pin: tuple[np.ndarray, float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The surface seen in joint space: (K_c [N m/rad], B_c [N m s/rad]), each shape (n, n).

    Along the normal n: J_c^T n k_w n^T J_c and J_c^T n b_w n^T J_c, for the contact point's position
    Jacobian J_c, shape (3, n). With ``pin`` = (M, omega): friction holding the tip (stick), each tangent t
    as a stiff critically damped spring of the tip's effective mass there, m_t = 1 / (t^T J_c M^-1 J_c^T t)
    (M the joint inertia [kg m^2], shape (n, n)), at omega [rad/s]: a point pinned for every motion much
    slower than omega (a tangent the arm cannot move the tip along is left out). Frictionless: no pin.
    """
    J = np.asarray(J_point, dtype=float)
    n_vec = np.asarray(normal, dtype=float)
    row = n_vec @ J
    K, B = k_surface * np.outer(row, row), b_surface * np.outer(row, row)
    if pin is not None:
        M, omega = pin
        Minv = np.linalg.inv(M)
        for t in tangents(n_vec):
            rt = t @ J
            mobility = float(rt @ Minv @ rt)
            if mobility <= 1e-12 * float(np.trace(Minv)):  # the arm cannot move the tip along t (a planar arm)
                continue
            m_t = 1.0 / mobility
            K += m_t * omega**2 * np.outer(rt, rt)
            B += 2.0 * m_t * omega * np.outer(rt, rt)
    return K, B


def tangents(normal: np.ndarray) -> list[np.ndarray]:
    """Two unit vectors orthogonal to the unit ``normal`` and to each other, shape (3,) each."""
    n_vec = np.asarray(normal, dtype=float)
    helper = np.eye(3)[int(np.argmin(np.abs(n_vec)))]
    t1 = np.cross(n_vec, helper)
    t1 /= np.linalg.norm(t1)
    return [t1, np.cross(n_vec, t1)]
