"""The gait state machine on synthetic force signals: early, on-time, late and forced touch-downs."""

import numpy as np
import pytest

from tvdcm_ocp.control.walking.gait import ContactParams, GaitPhase, GaitStateMachine
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.references.footsteps import FootPose, Footstep, FootstepPlan, Side, SoleGeometry

DS, SS, DT = 0.32, 1.28, 0.002
LEFT, RIGHT = FootPose(0.0, 0.085, 0.0), FootPose(0.0, -0.085, 0.0)
TARGET = FootPose(0.3, -0.085, 0.0)
PLAN = FootstepPlan(LEFT, RIGHT, (Footstep(Side.RIGHT, TARGET, DS, SS),
                                  Footstep(Side.LEFT, FootPose(0.6, 0.085, 0.0), DS, SS)),
                    SoleGeometry(0.105, 0.105, 0.13), 0.32, 0.5)


def _drive(sm, until, contact_at, sole=TARGET.position):
    """Tick to ``until``; the right foot is on the ground (500 N) before lift-off and from ``contact_at``."""
    out = []
    for k in range(int(round(until / DT)) + 1):
        t = k * DT
        swinging = DS <= t < contact_at
        force = np.array([700.0, 0.0 if swinging else 500.0])
        pos = np.array([LEFT.position, RIGHT.position if t < DS else sole])
        out += sm.update(t, force, pos, np.zeros(2))
    return out


def _touchdown(transitions):
    return next(tr for tr in transitions if tr.kind == "touchdown")


def test_lift_off_happens_at_the_planned_time():
    sm = GaitStateMachine(PLAN)
    tr = _drive(sm, DS + 0.01, contact_at=10.0)
    assert tr[0].kind == "lift_off" and tr[0].time == pytest.approx(DS)
    assert sm.phase is GaitPhase.SINGLE and sm.stance == (True, False)


def test_early_touchdown_in_the_last_part_of_the_swing_ends_it():
    sm = GaitStateMachine(PLAN)
    contact = DS + 0.8 * SS
    td = _touchdown(_drive(sm, contact + 0.01, contact))
    assert td.timing == "early" and td.time == pytest.approx(contact, abs=DT)
    assert td.offset == pytest.approx(0.2 * SS, abs=DT)
    assert sm.phase is GaitPhase.DOUBLE and sm.step == 1 and sm.phase_start == pytest.approx(td.time)


def test_contact_before_the_last_part_of_the_swing_is_ignored():
    sm = GaitStateMachine(PLAN)  # a scuff at 30 % of the swing does not end it
    _drive(sm, DS + 0.3 * SS, DS + 0.3 * SS - 0.05)
    assert sm.phase is GaitPhase.SINGLE


def test_contact_far_from_the_target_does_not_count():
    sm = GaitStateMachine(PLAN)
    far = TARGET.position + np.array([0.0, 0.0, 0.05])
    _drive(sm, DS + SS - 0.01, DS + 0.7 * SS, sole=far)
    assert sm.phase is GaitPhase.SINGLE


def test_on_time_touchdown():
    sm = GaitStateMachine(PLAN)
    td = _touchdown(_drive(sm, DS + SS + 0.01, DS + SS))
    assert td.timing == "on_time" and td.offset == pytest.approx(0.0, abs=1e-9)


def test_late_touchdown_holds_the_plan_clock_and_the_double_support_waits():
    sm = GaitStateMachine(PLAN)
    contact = DS + SS + 0.2
    transitions = _drive(sm, contact - 0.05, contact)
    assert not any(tr.kind == "touchdown" for tr in transitions)
    assert sm.phase is GaitPhase.SINGLE
    assert sm.plan_time(contact - 0.05) == pytest.approx(SS)  # held at the planned end
    td = _touchdown(_drive(GaitStateMachine(PLAN), contact + 0.01, contact))
    assert td.timing == "late" and td.offset == pytest.approx(-0.2, abs=DT)


def test_the_overrun_counts_only_the_time_a_swing_runs_past_its_planned_end():
    sm = GaitStateMachine(PLAN)
    assert sm.overrun(0.1) == 0.0  # double support
    contact = DS + SS + 0.126
    _drive(sm, DS + 0.5 * SS, contact)
    assert sm.overrun(DS + 0.5 * SS) == 0.0  # in time
    _drive(sm, contact - 0.01, contact)
    assert sm.overrun(contact - 0.01) == pytest.approx(0.116, abs=1e-12)
    _drive(sm, contact + 0.01, contact)
    assert sm.phase is GaitPhase.DOUBLE and sm.overrun(contact + 0.01) == 0.0


def test_touchdown_is_forced_after_the_longest_allowed_overrun():
    sm = GaitStateMachine(PLAN, ContactParams(max_late=0.3))
    td = _touchdown(_drive(sm, DS + SS + 0.4, contact_at=10.0, sole=TARGET.position + [0, 0, 0.1]))
    assert td.timing == "forced" and td.time == pytest.approx(DS + SS + 0.3, abs=DT)


def test_the_landed_pose_is_the_measured_one():
    sm = GaitStateMachine(PLAN)
    off = TARGET.position + np.array([0.004, -0.003, 0.001])
    _drive(sm, DS + SS + 0.01, DS + 0.9 * SS, sole=off)
    np.testing.assert_allclose(sm.landed[1].position, off)


def test_the_last_touchdown_stops_the_walk():
    steps = (Footstep(Side.RIGHT, TARGET, DS, SS),)
    sm = GaitStateMachine(FootstepPlan(LEFT, RIGHT, steps, PLAN.sole, 0.32, 0.5))
    kinds = [tr.kind for tr in _drive(sm, DS + SS + 0.01, DS + SS)]
    assert kinds == ["lift_off", "touchdown", "stop"] and sm.phase is GaitPhase.STOP
    assert sm.stance == (True, True)


def test_contact_params_are_validated():
    with pytest.raises(ConfigError, match="contact.early_fraction"):
        ContactParams(early_fraction=1.0)
    with pytest.raises(ConfigError, match="contact.touchdown_force"):
        ContactParams(touchdown_force=-1.0)
