"""MuJoCo arm with per-joint actuators, friction and co-located torque sensors.

The model file supplies everything physical: link inertias, armature (rotor
inertia), joint damping and frictionloss (gearbox viscous and Coulomb
friction), and per joint a torque actuator with a first-order lag
(dyntype="filter") and a torque limit (forcerange).

The torque sensor sits between gearbox and link: it measures the torque the
joint transmits to the link, actuator torque minus friction,
tau_s = qfrc_actuator + qfrc_passive + the Coulomb friction (the constraint
force of the joints' friction rows). A joint's position limit (its end stop,
modelled where the model file gives a range) acts on the link side and is not
in the reading, as on a real arm. Nor is a surface's contact (--environment), which acts on the links:
what the sensors feel of it is the torque the actuators add to hold against it.
"""

from __future__ import annotations

import mujoco
import numpy as np

from dicontrol.config.system_config import SystemConfig
from dicontrol.model.contact_model import SURFACE_GEOM, TIP_GEOM, contact_wrench
from dicontrol.model.mujoco_model import check_model, load_mujoco_model
from dicontrol.model.robots import get_robot

FRICTION_DOF = int(mujoco.mjtConstraint.mjCNSTR_FRICTION_DOF)


class ArmSimulation:
    """Steps the arm one control period at a time, holding each command."""

    def __init__(self, cfg: SystemConfig) -> None:
        spec = get_robot(cfg.robot)
        self.surfaces = cfg.surfaces
        self.tip_radius = cfg.tip_radius_m
        self.model = load_mujoco_model(spec, self.surfaces, cfg.tip_radius_m, timestep=1.0 / cfg.physics_rate_hz)
        self.data = mujoco.MjData(self.model)
        facts = check_model(self.model, spec)
        self.n = self.model.nv
        self.substeps = cfg.substeps
        self.dt = cfg.dt
        self.site = self.model.site(spec.ee_site).id
        self.body = int(self.model.site_bodyid[self.site])
        self.torque_limits = np.array(facts.torque_limits)  # [N m], shape (n,)
        self.wrench = np.zeros(6)
        self._wrench_on = False  # set_wrench keeps it: no array test per substep
        self.free_damping = self.model.dof_damping.copy()  # the joints' own damping, without brakes
        self.k = 0
        self._sensed: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # sense() of step k
        # The model's friction rows (one per dof with frictionloss): when these are all the constraint rows,
        # the constraint force is the friction (sense()). Models with equality or tendon constraints: -1.
        only_dofs = self.model.neq == 0 and self.model.ntendon == 0
        self.friction_rows = int(np.count_nonzero(self.model.dof_frictionloss > 0)) if only_dofs else -1
        self.data.qpos[:] = cfg.start_posture
        mujoco.mj_forward(self.model, self.data)
        # Start in static equilibrium: the actuators' lag state already holds gravity,
        # as on a real arm whose joints hold their load when control starts.
        self.data.act[:] = self.data.qfrc_bias
        mujoco.mj_forward(self.model, self.data)

    @property
    def t(self) -> float:
        """Simulation time of step k [s]."""
        return self.k * self.dt

    def sense(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-joint sensing at step k: q [rad], dq [rad/s], transmitted torque [N m]; each shape (n,).

        Computed once per step (the drives and the publishing both read it); the arrays are shared: read only.
        """
        if self._sensed is None:
            d = self.data
            tau = d.qfrc_actuator + d.qfrc_passive + self.friction()
            self._sensed = (d.qpos.copy(), d.qvel.copy(), tau)
        return self._sensed

    def friction(self) -> np.ndarray:
        """Coulomb friction torque on each joint [N m], shape (n,): the friction rows of the constraint force."""
        d = self.data
        if d.nefc == self.friction_rows:
            # Only the joints' friction rows are active (no limit reached): their force is the whole
            # constraint force, each row's Jacobian being 1 on its dof.
            return d.qfrc_constraint.copy()
        rows = d.efc_type[: d.nefc] == FRICTION_DOF
        # a dof friction row's Jacobian is 1 on its dof: summing its force per dof is J^T f
        return np.bincount(d.efc_id[: d.nefc][rows], weights=d.efc_force[: d.nefc][rows], minlength=self.n)

    def contact(self) -> tuple[np.ndarray, np.ndarray, int]:
        """The surfaces' wrench on the tip's body at the end-effector site, world frame, [N, N m], shape (6,);
        the tip sphere's penetration into each surface [m] (negative: its gap; a box: MuJoCo's distance when
        near), shape (surfaces,); and how many contacts there are (links included)."""
        d = self.data
        wrench = contact_wrench(self.model, d, self.body, self.site) if d.ncon else np.zeros(6)
        centre = d.site_xpos[self.site]
        depth = np.array(
            [
                s.penetration(centre, self.tip_radius) if s.normal is not None else self._box_penetration(i)
                for i, s in enumerate(self.surfaces)
            ]
        )
        return wrench, depth, int(d.ncon)

    def _box_penetration(self, surface: int) -> float:
        """The tip sphere's penetration into box ``surface`` [m]: from MuJoCo's distance of the two geoms."""
        fromto = np.zeros(6)
        geom = self.model.geom(SURFACE_GEOM.format(surface)).id
        tip = self.model.geom(TIP_GEOM).id
        return -float(mujoco.mj_geomDistance(self.model, self.data, geom, tip, 1.0, fromto))

    def set_wrench(self, force: np.ndarray, torque: np.ndarray) -> None:
        """Hold an external wrench (world frame) at the end-effector site from now on."""
        self.wrench[:3] = force
        self.wrench[3:] = torque
        self._wrench_on = bool(self.wrench.any())
        if not self._wrench_on:
            self.data.xfrc_applied[self.body] = 0.0

    def _apply_wrench(self) -> None:
        # xfrc_applied acts at the body's centre of mass: shift the torque to the site.
        d = self.data
        if not self._wrench_on:
            return
        f = self.wrench[:3]
        arm = d.site_xpos[self.site] - d.xipos[self.body]
        moment = np.zeros(3)
        mujoco.mju_cross(moment, arm, f)  # np.cross costs ~15 us here, this ~1 us
        d.xfrc_applied[self.body, :3] = f
        d.xfrc_applied[self.body, 3:] = self.wrench[3:] + moment

    def step(self, u: np.ndarray) -> None:
        """Integrate one control period with actuator inputs u [N m], shape (n,)."""
        self.data.ctrl[:] = u
        for _ in range(self.substeps):
            self._apply_wrench()
            mujoco.mj_step(self.model, self.data)
        # Recompute forces at the new state so the sensors read step k+1 exactly.
        mujoco.mj_forward(self.model, self.data)
        self.k += 1
        self._sensed = None

    def gravity(self) -> np.ndarray:
        """Gravity torque of the current posture [N m], shape (n,) (bias forces at rest)."""
        d = mujoco.MjData(self.model)
        d.qpos[:] = self.data.qpos
        mujoco.mj_forward(self.model, d)
        return d.qfrc_bias.copy()

    def engage_brakes(self, damping: float) -> np.ndarray:
        """Every joint's holding brake on (a viscous damping [N m s/rad]); return the torque that holds gravity."""
        self.model.dof_damping[:] = damping
        return np.clip(self.gravity(), -self.torque_limits, self.torque_limits)

    def release_brakes(self) -> None:
        """Every joint back to its own damping."""
        self.model.dof_damping[:] = self.free_damping

    def resume(self, k: int, q: np.ndarray) -> None:
        """Go on from step k at posture q [rad], shape (n,), at rest, the actuators holding gravity
        (a plant started again where its predecessor left the arm)."""
        self.k = k
        self.data.qpos[:] = q
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self.data.act[:] = np.clip(self.data.qfrc_bias, -self.torque_limits, self.torque_limits)
        mujoco.mj_forward(self.model, self.data)
        self._sensed = None

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """End-effector site position [m] and orientation quaternion [w, x, y, z], world frame."""
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, self.data.site_xmat[self.site])
        return self.data.site_xpos[self.site].copy(), quat
