"""The external wrench at the end effector from the joints' external torques: J^T w = tau_ext, solved for w.

Each joint's external torque is its share of the wrench the world puts on the arm, tau_ext = J^T w
(quasi-static: tau_ext = G(q) - tau_sensed, the model's gravity torque minus the torque sensor's
reading). J is the task Jacobian, square (the task of every arm here has as many coordinates as joints;
a redundant arm's extra coordinate is a joint angle, its row e_i), so the solution is exact: the
components on the task's loadable coordinates are the wrench, and a joint-angle coordinate's component is
the torque on that joint that no tip wrench explains (a contact on a link, or a model error): reported as
the residual, never folded into the wrench. Wrench components outside the task (a planar arm's out-of-plane
force) are not observable and read 0.
"""

from __future__ import annotations

import numpy as np

from coupler.task_space import TaskSpace, joint_coordinate


def estimate_wrench(J_task: np.ndarray, task: TaskSpace, tau_ext: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The tip wrench and the unexplained joint torques from the joints' external torques.

    Args:
        J_task: Task Jacobian at the posture, shape (m, n) (square unless a task has fewer coordinates).
        task: The task coordinates of its rows.
        tau_ext: Each joint's external torque [N m], shape (n,).

    Returns:
        (wrench [fx, fy, fz, tx, ty, tz] at the end-effector site, world frame [N, N m], shape (6,);
        residual [N m], shape (number of q<i> coordinates,), in task order). With m < n the least-squares
        solution, the residual then also holding nothing of what it leaves unexplained.
    """
    J = np.asarray(J_task, dtype=float)
    tau = np.asarray(tau_ext, dtype=float)
    if J.shape[0] == J.shape[1]:
        w = np.linalg.solve(J.T, tau)
    else:
        w = np.linalg.lstsq(J.T, tau, rcond=None)[0]
    extra = [i for i, c in enumerate(task.names) if joint_coordinate(c) is not None]
    loads = w.copy()
    loads[extra] = 0.0
    return task.to_wrench(loads), w[extra]
