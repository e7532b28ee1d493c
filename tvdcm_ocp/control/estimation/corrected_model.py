"""The controller's robot corrected by a :class:`~.stand_calibration.MassEstimate`.

With s = m_measured / m_model and delta = the measured minus the model CoM (horizontal, world frame)
in the posture q of the stand, every body j (mass m_j, CoM lever l_j and rotational inertia I_j in its
joint frame, world rotation R_j at q) becomes

    m_j' = s m_j,    l_j' = l_j + R_j^T delta,    I_j' = s I_j   (about the body's CoM),

so that at q the corrected model has exactly the measured mass, sum_j s m_j = s m_model, and CoM,
sum_j s m_j (c_j + delta) / (s m_model) = c_model + delta. Two numbers and a vector do not say which
body is off: a payload on the torso is spread over all bodies, right in what the DCM law and the
momentum task see (m, c), approximate in each joint's gravity torque (the posture task takes up the
rest). The joints, frames, limits and the standing posture are the model's.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin

from tvdcm_ocp.control.estimation.stand_calibration import MassEstimate
from tvdcm_ocp.robot.model import Robot


def corrected_robot(robot: Robot, estimate: MassEstimate, q: np.ndarray) -> Robot:
    """A copy of ``robot`` whose model has the estimate's mass and CoM in the posture q (nq,)
    (Pinocchio's order, the stand's); ``robot`` itself is not changed."""
    model = robot.model.copy()
    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
    s, delta = estimate.mass / robot.mass, estimate.com_offset
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        lever = inertia.lever + data.oMi[j].rotation.T @ delta
        model.inertias[j] = pin.Inertia(s * inertia.mass, lever, s * inertia.inertia)
    mass = float(sum(i.mass for i in model.inertias))
    com_before = robot.geometry.com
    com = pin.centerOfMass(model, model.createData(), robot.q_standing)
    shift = com - com_before
    geometry = dataclasses.replace(robot.geometry, com=com, com_height=robot.geometry.com_height + float(shift[2]),
                                   hip_from_com=robot.geometry.hip_from_com - shift)
    return dataclasses.replace(robot, model=model, mass=mass, geometry=geometry)
