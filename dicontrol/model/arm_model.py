"""Pinocchio view of a robot's model file: task Jacobian, inertia, gravity, pose.

The orchestrator schedules gains with it, each agent compensates its own
joint's gravity with it, and the experiments predict with it. MuJoCo reads
the same file in the plant (tests assert the two agree).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from coupler.task_space import TaskSpace
from dicontrol.common.errors import ModelError
from dicontrol.model.robot_spec import RobotSpec


def build_pinocchio_model(spec: RobotSpec) -> pin.Model:
    """The robot's model file as a Pinocchio model, with ``spec.locked`` joints held at 0."""
    try:
        full = pin.buildModelFromMJCF(str(spec.model_path))
    except (ValueError, RuntimeError, OSError) as exc:  # Pinocchio's parser errors, or no such file
        raise ModelError(f"Pinocchio cannot read the model file {spec.model_path}: {exc}") from None
    if not spec.locked:
        return full
    missing = [j for j in spec.locked if not full.existJointName(j)]
    if missing:
        raise ModelError(f"{spec.model_path} has no joints {missing} to lock")
    ids = [full.getJointId(j) for j in spec.locked]
    return pin.buildReducedModel(full, ids, pin.neutral(full))


class ArmModel:
    """Kinematics and dynamics of one robot, evaluated at a posture q [rad], shape (n,)."""

    def __init__(self, spec: RobotSpec) -> None:
        self.spec = spec
        self.model = build_pinocchio_model(spec)
        self.data = self.model.createData()
        if not self.model.existFrame(spec.ee_site):
            raise ModelError(f"{spec.model_path} has no site {spec.ee_site!r}")
        self.ee_frame = self.model.getFrameId(spec.ee_site)
        self.n = self.model.nv
        if self.n != spec.joints:
            raise ModelError(f"{spec.model_path}: {self.n} active joints, the catalogue says {spec.joints}")
        # rx/ry/rz are measured from the home orientation, the site's at the catalogue q0.
        self.task_space = TaskSpace(spec.task, self.ee_rotation(np.array(spec.q0, dtype=float)))

    def jacobian6(self, q: np.ndarray) -> np.ndarray:
        """Frame Jacobian of the end effector, world-aligned, shape (6, n): v [m/s], w [rad/s]."""
        return np.array(pin.computeFrameJacobian(self.model, self.data, q, self.ee_frame, pin.LOCAL_WORLD_ALIGNED))

    def task_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian of the task coordinates, shape (m, n)."""
        return self.task_space.jacobian(self.jacobian6(q))

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia D_theta including armature, [kg m^2], shape (n, n)."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Generalized gravity torque G(theta) [N m], shape (n,)."""
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector site position in the world frame [m], shape (3,)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.ee_frame].translation.copy()

    def ee_rotation(self, q: np.ndarray) -> np.ndarray:
        """End-effector site orientation in the world frame, shape (3, 3)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.ee_frame].rotation.copy()

    def task_error(self, target: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Task-coordinate error target - task_pose(q), shape (m,), rotations along the geodesic."""
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.ee_frame]
        return self.task_space.error(target, placement.translation, placement.rotation, q)

    def task_pose(self, q: np.ndarray) -> np.ndarray:
        """Task coordinates of the end effector at q, shape (m,) (see coupler.task_space)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.ee_frame]
        return self.task_space.values(placement.translation, placement.rotation, q)
