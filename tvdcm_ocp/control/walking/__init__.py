"""Walking (layer 4): gait state machine, swing trajectories, replanning walking controller."""

from tvdcm_ocp.control.walking.controller import REPLAN_MODES, Replan, WalkingController, WalkingParams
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
    "WalkingController",
    "WalkingParams",
    "preview",
]
