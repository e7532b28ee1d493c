"""Step adjustment on the walking robot (MuJoCo, closed loop): without a push it changes nothing;
a push in swing that makes the robot fall without it is recovered with it."""

import dataclasses

import numpy as np
import pytest

from tvdcm_ocp.control.walking.step_adjustment import StepAdjustmentParams
from tvdcm_ocp.experiments.walk_pushes import aimed, phase_start
from tvdcm_ocp.sim.loop import Push
from tvdcm_ocp.sim.walk_metrics import walk_metrics
from tvdcm_ocp.sim.walking import simulate_walk
from walking_fixtures import walk_setup


def walk(adjust: bool, direction: str | None = None, speed: float = 0.0):
    setup = walk_setup(n_steps=2, stride=0.25, replan="every_tick")
    pushes = ()
    if direction is not None:  # footstep 1 (the left foot) swings; pushed half-way
        start, length = phase_start(setup.footsteps, 1, "single")
        pushes = (Push(start + 0.5 * length, aimed(direction, speed, 0.0, setup.footsteps.steps[1].side)),)
    walking = dataclasses.replace(setup.walking, step_adjustment=StepAdjustmentParams(enabled=adjust))
    setup = dataclasses.replace(setup, walking=walking, pushes=pushes)
    result = simulate_walk(setup)
    return result, walk_metrics(setup, result)


@pytest.mark.slow
def test_without_a_push_step_adjustment_keeps_the_nominal_steps_and_the_walk_unchanged():
    plain, plain_m = walk(False)
    adjusted, adjusted_m = walk(True)
    assert plain_m["completed"] and adjusted_m["completed"]
    assert adjusted.controller.adjustments == []
    assert adjusted.controller.footsteps == adjusted.controller.nominal
    for key in ("dcm_ref", "vrp_cmd", "tau"):
        assert np.abs(adjusted.loop.log[key] - plain.loop.log[key]).max() == 0.0, key
    # the predicted offset at touch-down stayed below the trigger all along
    assert adjusted_m["step_adjustment"]["max_predicted_offset_m"] < StepAdjustmentParams().trigger


@pytest.mark.slow
def test_a_forward_push_mid_swing_that_fells_the_robot_is_recovered_by_stepping():
    # 0.6 m/s (IHMC's level) moves the DCM 0.17 m forward, 0.64 s before the planned touch-down
    _, plain = walk(False, "forward", 0.6)
    result, adjusted = walk(True, "forward", 0.6)
    assert plain["fell"]
    assert adjusted["completed"], adjusted["fall_reason"]
    sa = adjusted["step_adjustment"]
    assert sa["adjustments"] > 0 and sa["refusals"] == 0
    ctrl = result.controller
    moved = ctrl.footsteps.steps[1].pose.x - ctrl.nominal.steps[1].pose.x
    assert moved > 0.1  # the swinging foot landed well ahead of its nominal foothold
    assert ctrl.footsteps.steps[1].ss_duration < ctrl.nominal.steps[1].ss_duration  # and early
    # it reached the adjusted foothold (landing error <= 2 cm, counted by footholds_reached)
    assert adjusted["footholds_reached"] == adjusted["steps_planned"]
