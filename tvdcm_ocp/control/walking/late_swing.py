"""The DCM reference of a late swing: the current single support extended past its planned end.

When the swing foot has not touched down at its planned time the robot is still on one foot, so the
VRP cannot move to the next foothold as the plan's double support has it do; the plan clock holds
at the swing's end (:meth:`~.gait.GaitStateMachine.plan_time`). Holding the *DCM* there as well
would freeze the reference while the measured DCM keeps diverging from the stance foot, and the
PI law would then push the CoP against a motion that is the physics of the late contact, not an
error (the frozen reference took the error from 0.3 cm to 7 cm in 0.1 s on a 0.20 m step-down).

What the robot does over the overrun is what eq. 10 says with the VRP held where the plan leaves it
at the end of the swing: xi_dot = s (xi - r), s = omega - omega_dot / omega. So the reference
continues by that law, with omega, omega_dot (hence s) and r held at their values at the planned
touch-down T, r taken from the plan's own DCM and DCM rate there (r = xi_T - xi_dot_T / s, which is
the plan's VRP wherever the plan satisfies eq. 10):

    xi_r(T + d) = r + exp(s d) (xi_T - r),    xi_dot_r(T + d) = s exp(s d) (xi_T - r),

in x and y, continuous in xi and xi_dot at d = 0, and the feed-forward VRP of the PI law stays r,
on the stance foot. The vertical DCM is held at its value at T with zero rate: the CoM height
plan's quintic pieces end at rest there (a held VRP height would otherwise make the height
diverge). When the foot lands, the touch-down replan starts from the measured DCM as for any
landing (:class:`~.replanner.PreviewReplanner`), so the remaining footsteps are re-timed by the
overrun exactly, without guessing a margin. This is preferred to a replan at the overrun (a preview that
starts in single support with a guessed extension): the extension needs no MPC solve on the tick
the swing overruns, cannot over- or under-shoot the real landing time, and is the same law the
planner's reverse-time DCM integrates (eq. 17 with a constant VRP).
"""

from __future__ import annotations

import math

import numpy as np

from tvdcm_ocp.control.dcm_controller import DcmReference


def extended_single_support(at_end: DcmReference, overrun: float) -> DcmReference:
    """The reference ``overrun`` [s] (>= 0) after the planned touch-down, from the plan's reference
    ``at_end`` there (xi (3,) [m], xi_dot (3,) [m/s], omega [1/s], omega_dot [1/s^2]): x, y by
    eq. 10 in closed form with omega, omega_dot and the VRP held; z held. ``overrun`` 0 returns
    ``at_end`` itself."""
    if overrun <= 0.0:
        return at_end
    w, wd = at_end.omega, at_end.omega_rate
    s = w - wd / w  # eq. 10's rate [1/s]
    grow = math.exp(s * overrun)
    dcm, rate = at_end.dcm.copy(), np.zeros(3)
    rate[:2] = grow * at_end.dcm_rate[:2]
    dcm[:2] += (grow - 1.0) * at_end.dcm_rate[:2] / s  # (grow - 1) (xi_T - r)
    return DcmReference(dcm, rate, w, wd)
