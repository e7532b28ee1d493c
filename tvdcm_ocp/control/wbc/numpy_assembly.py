"""The whole-body QP summed from its task and constraint objects in numpy: the readable definition.

x = [a (nv); f (24)]: joint and base accelerations and the 4 x 3 corner forces of each foot. The
cost is the stacked least squares of the tasks (eqs. of :mod:`~tvdcm_ocp.control.wbc.tasks`), the
constraints the rows of :mod:`~tvdcm_ocp.control.wbc.constraints`; tau = G x + b maps the solution
to torques. The compiled assembly builds the same QP (tested to 1e-12).
"""

from __future__ import annotations

import numpy as np

from tvdcm_ocp.control.wbc.command import WbcCommand
from tvdcm_ocp.control.wbc.problem import RobotTerms
from tvdcm_ocp.control.wbc.qp import DenseQp, QpSolution
from tvdcm_ocp.control.wbc.task_set import WbcTasks


class NumpyAssembly:
    """Builds (H, g, A, lba, uba) for the terms of the last update and solves it with ``backend``."""

    def __init__(self, tasks: WbcTasks, terms: RobotTerms, nu: int, backend: str):
        self.tasks, self.terms = tasks, terms
        self.nx = terms.nv + terms.nf
        self.qp = DenseQp(self.nx, WbcTasks.rows(nu), backend)
        self._data = None
        self._torque_map = None
        self._constant = (None, None)  # (weights, Hessian) of the state-independent tasks

    def build(self, command: WbcCommand):
        """(H (nx, nx), g (nx,), A (m, nx), lba (m,), uba (m,)) of the QP; also sets the torque map."""
        t, terms = self.tasks, self.terms
        JcT = terms.contact_jacobian_transpose()
        t.linear_momentum.target = np.asarray(command.linear_momentum_rate, dtype=float)
        for task, target in ((t.pelvis, command.pelvis_rotation), (t.torso, command.torso_rotation)):
            task.target.rotation = np.eye(3) if target is None else np.asarray(target, dtype=float)
        if command.posture is not None:
            t.posture.reference = np.asarray(command.posture, dtype=float)
        nv = terms.nv
        H = self._constant_hessian().copy()
        g = np.concatenate([self.posture_gradient(), t.linear_momentum.objective(terms).c])  # c: force block
        J, r = self._stacked_residuals(command)
        H[:nv, :nv] += J.T @ J
        g[:nv] -= J.T @ r
        t.angular_momentum.objective(terms).add_to(H, g)
        self._torque_map = t.torque_limits.torque_map(terms, JcT)
        cons = [t.dynamics.constraint(terms, JcT), t.contacts.constraint(terms, command.stance),
                t.friction.constraint(terms, command.stance, command.normal_force_limit),
                t.joint_ranges.constraint(terms),
                t.torque_limits.constraint(terms, JcT, self._torque_map)]
        return (H, g, np.vstack([c.G for c in cons]), np.concatenate([c.lower for c in cons]),
                np.concatenate([c.upper for c in cons]))

    def _stacked_residuals(self, command: WbcCommand) -> tuple[np.ndarray, np.ndarray]:
        """sqrt(w) J and sqrt(w) r of the frame tasks, stacked: one J^T J product for all of them."""
        t, terms = self.tasks, self.terms
        stacked = [t.pelvis, t.torso]
        for i, side in enumerate(("left", "right")):
            if not command.stance[i]:
                task = t.swing[side]
                if side in command.foot_targets:
                    pose, vel, acc = command.foot_targets[side]
                else:  # no target given: hold the foot where it is
                    pose, vel, acc = terms.foot_pose[i], np.zeros(6), np.zeros(6)
                task.target, task.target_velocity, task.target_acceleration = pose, vel, acc
                stacked.append(task)
        Js, rs = [], []
        for task in stacked:
            J, r = task.residual(terms)
            w = np.sqrt(task.weight)
            Js.append(w * J)
            rs.append(w * r)
        return np.vstack(Js), np.concatenate(rs)

    def _constant_hessian(self) -> np.ndarray:
        """Sum of the state-independent Hessians (linear momentum, posture, regularization),
        rebuilt when one of their weights changes."""
        t = self.tasks
        key = (t.linear_momentum.weight, t.posture.weight, t.regularization.acceleration_weight,
               t.regularization.force_weight)
        if self._constant[0] != key:
            H, g = t.regularization.objective(self.terms).full(self.nx)
            for task in (t.linear_momentum, t.posture):
                task.objective(self.terms).add_to(H, g)
            self._constant = (key, H)
        return self._constant[1]

    def posture_gradient(self) -> np.ndarray:
        """(nv,) gradient of the posture task on the acceleration block (its Hessian is constant)."""
        g = np.zeros(self.terms.nv)
        g[6:] = -self.tasks.posture.weight * self.tasks.posture.target_acceleration(self.terms)
        return g

    def load(self, command: WbcCommand) -> bool:
        """Build this tick's QP for :meth:`solve`; whether its data is finite."""
        self._data = H, g, A, _, _ = self.build(command)
        return bool(np.isfinite(H).all() and np.isfinite(g).all() and np.isfinite(A).all())

    def solve(self) -> QpSolution:
        return self.qp.solve(*self._data)

    def torques(self, sol: QpSolution) -> tuple[np.ndarray, QpSolution]:
        """(tau (nu,) [N m], the solution in x = [a; f])."""
        G, b = self._torque_map
        return G @ sol.x + b, sol
