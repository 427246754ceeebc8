"""Pinocchio view of a robot's model file: task Jacobian, inertia, gravity, pose.

The orchestrator schedules gains with it, each agent compensates its own
joint's gravity with it, and the experiments predict with it. MuJoCo reads
the same file in the plant (tests assert the two agree).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from dic_common.robots import RobotSpec


class ArmModel:
    """Kinematics and dynamics of one robot, evaluated at a posture q [rad], shape (n,)."""

    def __init__(self, spec: RobotSpec) -> None:
        self.spec = spec
        self.model = pin.buildModelFromMJCF(str(spec.model_path))
        self.data = self.model.createData()
        if not self.model.existFrame(spec.ee_site):
            raise ValueError(f"{spec.model_path} has no site {spec.ee_site!r}")
        self.ee_frame = self.model.getFrameId(spec.ee_site)
        self.rows = list(spec.task_rows)
        self.n = self.model.nv

    def jacobian6(self, q: np.ndarray) -> np.ndarray:
        """Frame Jacobian of the end effector, world-aligned, shape (6, n): v [m/s], w [rad/s]."""
        return np.array(pin.computeFrameJacobian(self.model, self.data, q, self.ee_frame,
                                                 pin.LOCAL_WORLD_ALIGNED))

    def task_jacobian(self, q: np.ndarray) -> np.ndarray:
        """Jacobian of the task coordinates, shape (m, n)."""
        return self.jacobian6(q)[self.rows]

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

    def task_pose(self, q: np.ndarray) -> np.ndarray:
        """Task coordinates of the end effector at q, shape (m,) (see coupler.task_space)."""
        from coupler.task_space import task_from_pose_matrix

        pin.framesForwardKinematics(self.model, self.data, q)
        placement = self.data.oMf[self.ee_frame]
        return task_from_pose_matrix(self.spec.task, placement.translation, placement.rotation)
