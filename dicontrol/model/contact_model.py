"""Surfaces in the arm's MuJoCo model: slabs and boxes, a tip sphere, and contact pairs tuned so that a soft
surface's force is its stiffness times the penetration plus its damping times the penetration rate.

Why the tuning works. MuJoCo solves each contact row for a force f that makes the row's acceleration a1
approach a reference ``aref = -b v - k d r`` (r < 0 the penetration, v its rate), softened by the impedance
d: f = -(A + R)^-1 (a0 - aref) with R = (1 - d)/d A~, where a0 is the acceleration without the contact, A
the row's inverse effective mass and A~ MuJoCo's approximation of it (``body_invweight0``, computed once at
compile time, so a constant per body). With solref = (-s0, -s1) MuJoCo takes k = s0 / d^2 and b = s1 / d.
For d -> 0, A + R -> A~ / d, and

    f = -(1/A~) (s0 r + s1 v) - (d/A~) a0 + O(d) relative,

so s0 = K A~ and s1 = B A~ give f = -(K r + B v): the surface's own law, in N, whatever the arm's posture.
With d = 1e-4 (MuJoCo's smallest impedance) the rest is 1e-4 relative; measured on planar3r and panda at
2 mm, with and without a penetration rate: within 0.005 % and 0.03 % (tests/model/test_contact_model.py).

Friction. A small d would make friction as soft as the normal direction, so the model's ``impratio`` (the
friction rows' impedance over the normal row's) is 1e6: friction is then nearly a hard constraint whose
reference, ``solreffriction``, stops a slip at 1/4 of its speed per physics step. Cones are elliptic, so the
normal row stays the one above. A rigid surface is MuJoCo's stiffest stable contact instead: time constant two
physics steps, critically damped, impedance 0.99.

Which geoms touch: the tip sphere (radius ``tip_radius``, centred at the end-effector site, on its body),
and every geom of the other bodies that move (not welded to the world), each against every surface, through
explicit contact pairs (the models' own geoms keep contype 0: links never collide with each other). The
end effector's body touches with the sphere only: its own geoms enclose the site on most models (a link's
capsule ending there, a hand) and would otherwise always touch before the tip.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from dicontrol.model.surfaces import Surface

TIP_GEOM = "dic_tip"
SURFACE_GEOM = "dic_surface{}"  # .format(index in the configuration)
CONTACT_IMPEDANCE = 1e-4  # d of a soft surface's contact: MuJoCo's smallest (mjMINIMP)
FRICTION_IMPRATIO = 1e6  # friction rows' impedance over the normal row's
FRICTION_STOP_PER_STEP = 0.25  # a soft surface's friction takes this fraction of a slip's speed per physics step
RIGID_IMPEDANCE = 0.99
SURFACE_RGBA = (0.55, 0.55, 0.6, 0.35)
TIP_RGBA = (0.9, 0.5, 0.1, 1.0)


@dataclass(frozen=True)
class ContactPair:
    """One pair of geoms that may touch: a surface's (``surface``: its index) and one of the arm's."""

    surface: int
    geom: str
    body: str


def soft_solref(stiffness: float, damping: float, invweight: float) -> tuple[float, float]:
    """MuJoCo's solref (-s0, -s1) that gives a contact the force law stiffness r + damping v (module docstring).

    Args:
        stiffness: The surface's normal stiffness [N/m], > 0.
        damping: Its normal damping [N s/m], >= 0.
        invweight: The touching body's translational ``body_invweight0`` [1/kg], > 0 (the world's is 0).
    """
    return -stiffness * invweight, -damping * invweight


def friction_solref(timestep: float) -> tuple[float, float]:
    """The soft surfaces' ``solreffriction``: a slip's speed falls by FRICTION_STOP_PER_STEP per physics step
    [timestep s]: b = FRICTION_STOP_PER_STEP / timestep [1/s], given as -b d (MuJoCo divides by d)."""
    return -1.0, -FRICTION_STOP_PER_STEP / timestep * CONTACT_IMPEDANCE


def rigid_solref(timestep: float) -> tuple[float, float]:
    """A rigid surface's solref: time constant two physics steps [s] (MuJoCo's stable minimum), damping ratio 1."""
    return 2.0 * timestep, 1.0


def add_surfaces(
    mj: mujoco.MjSpec, surfaces: tuple[Surface, ...], tip_radius: float, ee_site: str
) -> list[ContactPair]:
    """Add the surfaces, the tip sphere and their contact pairs to ``mj`` (before it is compiled); return the pairs
    in the order added. The pairs' solref are placeholders until ``tune_pairs`` runs on the compiled model."""
    if not surfaces:
        return []
    site = next((s for s in mj.sites if s.name == ee_site), None)
    if site is None:
        raise ValueError(f"the model has no end-effector site {ee_site!r}")
    mj.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    mj.option.impratio = FRICTION_IMPRATIO
    tip_body = site.parent
    tip_body.add_geom(
        name=TIP_GEOM,
        type=mujoco.mjtGeom.mjGEOM_SPHERE,
        size=[tip_radius, 0, 0],
        pos=site.pos,
        contype=0,
        conaffinity=0,
        rgba=list(TIP_RGBA),
        density=0.0,
    )
    for i, s in enumerate(surfaces):
        mj.worldbody.add_geom(
            name=SURFACE_GEOM.format(i),
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[v / 2 for v in s.size],
            pos=list(s.centre),
            contype=0,
            conaffinity=0,
            rgba=list(SURFACE_RGBA),
        )
    for i, g in enumerate(mj.geoms):  # pairs name their geoms
        if not g.name:
            g.name = f"dic_geom{i}"
    touching = [(g, b) for g, b in _moving_geoms(mj) if b != tip_body.name or g == TIP_GEOM]
    pairs: list[ContactPair] = []
    for i, s in enumerate(surfaces):
        for geom, body in touching:
            mu = s.friction
            mj.add_pair(
                name=f"dic_pair{len(pairs)}",
                geomname1=SURFACE_GEOM.format(i),
                geomname2=geom,
                condim=3 if mu > 0 else 1,
                friction=[max(mu, 1e-9), max(mu, 1e-9), 0.005, 1e-4, 1e-4],
            )
            pairs.append(ContactPair(i, geom, body))
    return pairs


def _moving_geoms(mj: mujoco.MjSpec) -> list[tuple[str, str]]:
    """(geom, body) of every geom (all named) on a body that moves, in the compiled model's order."""
    probe = mj.compile()  # which bodies are welded to the world is the compiler's to say
    out = []
    for g in range(probe.ngeom):
        body = int(probe.geom_bodyid[g])
        if int(probe.body_weldid[body]) != 0:
            out.append(
                (
                    mujoco.mj_id2name(probe, mujoco.mjtObj.mjOBJ_GEOM, g),
                    mujoco.mj_id2name(probe, mujoco.mjtObj.mjOBJ_BODY, body) or f"#{body}",
                )
            )
    return out


def tune_pairs(model: mujoco.MjModel, surfaces: tuple[Surface, ...], pairs: list[ContactPair]) -> None:
    """Set each pair's solref, solreffriction and solimp in the compiled ``model`` (module docstring)."""
    h = float(model.opt.timestep)
    for p, pair in enumerate(pairs):
        s = surfaces[pair.surface]
        body = (
            mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, pair.body)
            if not pair.body.startswith("#")
            else int(pair.body[1:])
        )
        if s.stiffness is None:
            model.pair_solref[p] = rigid_solref(h)
            model.pair_solreffriction[p] = (0.0, 0.0)  # the solref's
            model.pair_solimp[p] = (RIGID_IMPEDANCE, RIGID_IMPEDANCE, 0.001, 0.5, 2.0)
            continue
        invweight = float(model.body_invweight0[body, 0])
        model.pair_solref[p] = soft_solref(s.stiffness, s.damping, invweight)
        model.pair_solreffriction[p] = friction_solref(h)
        model.pair_solimp[p] = (CONTACT_IMPEDANCE, CONTACT_IMPEDANCE, 0.001, 0.5, 2.0)


def contact_wrench(model: mujoco.MjModel, data: mujoco.MjData, tip_body: int, site: int) -> np.ndarray:
    """The surfaces' wrench on the arm at the end-effector site, world frame: [fx, fy, fz, tx, ty, tz] [N, N m],
    shape (6,), summed over every contact of the tip's body (torques about the site)."""
    out = np.zeros(6)
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        if c.exclude != 0 or c.efc_address < 0:
            continue
        b1, b2 = int(model.geom_bodyid[c.geom1]), int(model.geom_bodyid[c.geom2])
        if tip_body not in (b1, b2):
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        frame = c.frame.reshape(3, 3)  # rows: the normal (from geom1 to geom2) and two tangents
        force = frame.T @ f6[:3]  # on geom2, world frame
        torque = frame.T @ f6[3:]
        if b1 == tip_body:  # the arm is geom1: it feels the opposite
            force, torque = -force, -torque
        out[:3] += force
        out[3:] += torque + np.cross(c.pos - data.site_xpos[site], force)
    return out
