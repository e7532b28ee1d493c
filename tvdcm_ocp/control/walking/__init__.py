"""Walking (layer 4): gait state machine, swing trajectories, replanning walking controller."""

from tvdcm_ocp.control.walking.controller import WalkingController
from tvdcm_ocp.control.walking.params import REPLAN_MODES, WalkingParams
from tvdcm_ocp.control.walking.records import Replan, WalkLog
from tvdcm_ocp.control.walking.footstep_update import preview
from tvdcm_ocp.control.walking.gait import ContactParams, GaitPhase, GaitStateMachine, Transition
from tvdcm_ocp.control.walking.swing import SwingParams, SwingSample, SwingTrajectory

__all__ = [
    "REPLAN_MODES",
    "ContactParams",
    "GaitPhase",
    "GaitStateMachine",
    "Replan",
    "SwingParams",
    "SwingSample",
    "SwingTrajectory",
    "Transition",
    "WalkLog",
    "WalkingController",
    "WalkingParams",
    "preview",
]
