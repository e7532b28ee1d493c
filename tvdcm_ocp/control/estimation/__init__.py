"""What the controller's model gets wrong, measured on the robot: the total mass and the horizontal CoM
from the contact forces of a still stand (:mod:`.stand_calibration`), and the model corrected by them
(:mod:`.corrected_model`); online, the vertical force it gets wrong, from the contact forces while
walking (:mod:`.momentum_observer`)."""

from tvdcm_ocp.control.estimation.corrected_model import corrected_robot
from tvdcm_ocp.control.estimation.momentum_observer import ObserverSettings, VerticalForceObserver
from tvdcm_ocp.control.estimation.stand_calibration import MassEstimate, StandCalibration, estimate_from_stand

__all__ = ["MassEstimate", "ObserverSettings", "StandCalibration", "VerticalForceObserver", "corrected_robot",
           "estimate_from_stand"]
