"""The still stand before a walk that measures the robot's mass and CoM (see
:mod:`tvdcm_ocp.control.estimation.stand_calibration`): the robot holds its CoM where it stands with
the controller's own model, then the last ``window`` of the contact forces gives the estimate."""

from __future__ import annotations

from typing import Callable

import numpy as np

from tvdcm_ocp.control.balance_reference import natural_frequency, standing_reference
from tvdcm_ocp.control.dcm_controller import DcmController
from tvdcm_ocp.control.estimation import MassEstimate, StandCalibration, estimate_from_stand
from tvdcm_ocp.control.wbc.controller import WholeBodyController
from tvdcm_ocp.sim.fall import FallDetector
from tvdcm_ocp.sim.loop import LoopResult, run_closed_loop
from tvdcm_ocp.sim.mujoco_sim import Simulator


def stand_and_calibrate(sim: Simulator, wbc: WholeBodyController, dcm: DcmController, calibration: StandCalibration,
                        control_decimation: int, fall: FallDetector,
                        sensing: Callable | None = None,
                        frame_callback: Callable[[float], None] | None = None) -> tuple[LoopResult, MassEstimate | None]:
    """(the stand's loop, the estimate; None if the robot did not stand to the end). The state after
    it is where the walk starts; ``sim``'s clock has advanced by ``calibration.duration``.
    ``frame_callback(t)``: after each control tick's physics (as in :func:`~tvdcm_ocp.sim.loop.run_closed_loop`)."""
    q, v = sim.state()
    wbc.update(q, v)
    com = wbc.com
    sole_z = float(wbc.terms.foot_p[:, 2].mean())
    reference = standing_reference(com, natural_frequency(com[2] - sole_z))
    loop = run_closed_loop(sim, wbc, dcm, reference, calibration.duration, control_decimation, (), fall,
                           None, frame_callback, sensing)
    if not loop.survived:
        return loop, None
    L = loop.log
    dt = sim.dt * control_decimation
    n = len(L["t"])
    window = window_ticks(calibration, dt, n)
    a = n - 1 - window  # forces of ticks a .. n-2, velocities at their starts and the end of the last
    sole_height = L["foot_pos"][a:n - 1, :, 2].mean(axis=1)
    estimate = estimate_from_stand(L["force_meas"][a:n - 1], L["cop_meas"][a:n - 1], sole_height, L["com"][a:n],
                                   L["com_vel"][a:n], L["angular_momentum"][a:n], dt, wbc.robot.mass)
    return loop, estimate


def window_ticks(calibration: StandCalibration, dt: float, n: int) -> int:
    """Control periods (of dt [s]) the estimate averages over a stand of n ticks: the last ``window``."""
    return min(n - 1, int(round(calibration.window / dt)))
