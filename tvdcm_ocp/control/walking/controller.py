"""The walking controller: footsteps -> per-tick :class:`~tvdcm_ocp.control.reference.ControlTarget`.

Each tick it (1) advances the :class:`~.gait.GaitStateMachine` on the measured sole forces and
positions, (2) at the start of every double support (a touch-down, or t = 0) plans a preview of
``preview_steps`` footsteps from the *landed* feet (:class:`~.replanner.PreviewReplanner`, by the
MPC variant of :mod:`.variants`), (3) in single support, with step adjustment enabled, moves the
next footholds after a push (:class:`~.adjusting.StepAdjusting`), (4) takes the DCM reference from
its source (:mod:`.dcm_source`: the plan sampled at the plan clock, its single support extended
by eq. 10 while a swing overruns (:mod:`.late_swing`), or, with ``replan: every_tick``, the MPC
re-solved from the measured DCM on the window that starts now), and (5) adds
the swing-foot target and the normal-force bounds that unload a foot before lift-off and load it
after touch-down (:class:`ContactSchedule`). Each collaborator is chosen once, here; all of them
record into one :class:`~.records.WalkLog`.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from tvdcm_ocp.control.dcm_controller import DcmReference
from tvdcm_ocp.control.reference import ControlTarget, Measurement
from tvdcm_ocp.control.walking.adjusting import NoStepAdjustment, StepAdjusting
from tvdcm_ocp.control.walking.dcm_source import dcm_source
from tvdcm_ocp.control.walking.footstep_update import preview  # noqa: F401  (part of this module's API)
from tvdcm_ocp.control.walking.gait import GaitPhase, GaitStateMachine
from tvdcm_ocp.control.walking.late_swing import extended_single_support
from tvdcm_ocp.control.walking.params import (REPLAN_MODES, VARIANTS, OmegaLimit, WalkingParams,  # noqa: F401
                                              ZmpLimit)
from tvdcm_ocp.control.walking.records import (ConstrainedSolve, HeightReplan, Landing, Replan,  # noqa: F401
                                               WalkLog)
from tvdcm_ocp.control.walking.replanner import PreviewReplanner
from tvdcm_ocp.control.walking.swing import SwingTrajectory, swept_height
from tvdcm_ocp.control.walking.variants import preview_variant
from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.references.footsteps import FootPose, FootstepPlan, Side, mean_yaw, yaw_matrix
from tvdcm_ocp.references.polynomials import min_jerk
from tvdcm_ocp.references.terrain import Terrain

_PHASE_CODE = {GaitPhase.DOUBLE: 0, GaitPhase.SINGLE: 1, GaitPhase.STOP: 2}


def _constant(values) -> np.ndarray:
    a = np.array(values, dtype=float)
    a.flags.writeable = False
    return a


# what a tick logs where nothing varies (the loop copies each into its log): no array built per tick
_NO_SWING = _constant([math.nan] * 3)
_STANCE_ROW = {(left, right): _constant([left, right]) for left in (False, True) for right in (False, True)}


class ContactSchedule:
    """The contact part of a tick's target: the swing foot's pose, velocity and acceleration, and
    each foot's normal-force bound: ramped down over the double support before its lift-off,
    ramped up to ``full_load`` body weights over ``load_fraction`` of the double support after its
    touch-down (min-jerk ramps)."""

    def __init__(self, params: WalkingParams):
        self.full_load = params.full_load * params.planner.mass * GRAVITY  # [N]
        self.load_fraction = params.load_fraction

    def __call__(self, t: float, gait: GaitStateMachine, footsteps: FootstepPlan, swing: SwingTrajectory | None,
                 sole_z: tuple[float, float]):
        """(limits (2,) [N], foot targets, swing target (3,) [m] (NaN outside a swing), yaws (2,) [rad]);
        ``sole_z``: the measured (left, right) sole heights [m] a late swing descends from."""
        limits, targets, swing_target = [math.inf, math.inf], {}, _NO_SWING
        yaws = [gait.landed[0].yaw, gait.landed[1].yaw]
        phase_t = gait.phase_time(t)
        if gait.phase is GaitPhase.SINGLE:
            side = gait.swing_side
            s = swing(phase_t, sole_z[0 if side is Side.LEFT else 1])
            targets[side.value] = (pin.SE3(yaw_matrix(s.yaw), s.position), s.velocity, s.acceleration)
            swing_target = s.position
            yaws[0 if side is Side.LEFT else 1] = s.yaw
            return limits, targets, swing_target, yaws
        stop = gait.phase is GaitPhase.STOP
        ds = footsteps.final_ds_duration if stop else footsteps.steps[gait.step].ds_duration
        if gait.phase is GaitPhase.DOUBLE:  # unload the foot that leaves next
            leaving = 0 if footsteps.steps[gait.step].side is Side.LEFT else 1
            limits[leaving] = self.full_load * (1.0 - min_jerk(phase_t / ds)[0])
        if gait.step > 0:  # load the foot that just landed
            landed = 0 if footsteps.steps[gait.step - 1].side is Side.LEFT else 1
            ramp = self.load_fraction * ds
            if phase_t < ramp:
                limits[landed] = self.full_load * min_jerk(phase_t / ramp)[0]
        return limits, targets, swing_target, yaws


class WalkingController:
    """``controller(t, measurement) -> ControlTarget`` for a walk over ``footsteps``.

    t is the walk time [s] (0 at the start). The footsteps' initial feet must be where the robot
    stands. Public state: ``gait`` (phases, transitions), ``footsteps`` (as adjusted; ``nominal``
    as given), ``plan`` (the current preview, :class:`~tvdcm_ocp.planning.plan.Plan`) and
    ``plan_start`` (its t = 0 in walk time [s]), ``log`` (:class:`~.records.WalkLog`, its lists
    also as attributes: ``replans``, ``landings``, ``adjustments``, ...).
    """

    def __init__(self, footsteps: FootstepPlan, params: WalkingParams, control_period: float = 0.002,
                 terrain: Terrain | None = None):
        self.footsteps = self.nominal = footsteps  # footsteps follows the adjustments
        self.terrain = terrain  # swings clear the terrain under their path (None: only the footholds)
        self.control_period, self.params = control_period, params
        self.gait = GaitStateMachine(footsteps, params.contact)
        self.log = WalkLog()
        variant = preview_variant(params, self.log)
        self.replanner = PreviewReplanner(footsteps, params, variant, self.log)
        self.dcm = dcm_source(params, variant, self.log, control_period, self.replanner.capacity)
        self.adjusting = (StepAdjusting(params, footsteps, terrain, self.replanner, self.log)
                          if params.step_adjustment.enabled else NoStepAdjustment())
        self.contacts = ContactSchedule(params)
        self.swing: SwingTrajectory | None = None

    replans = property(lambda self: self.log.replans)
    landings = property(lambda self: self.log.landings)
    adjustments = property(lambda self: self.log.adjustments)
    capture_log = property(lambda self: self.log.capture_log)
    constrained = property(lambda self: self.log.constrained)
    height_replans = property(lambda self: self.log.height_replans)
    mpc_wall_time = property(lambda self: self.log.mpc_wall_time)
    refused_ticks = property(lambda self: self.log.refused_ticks)
    constraint_checks = property(lambda self: self.log.constraint_checks)
    plan = property(lambda self: self.replanner.plan)
    plan_start = property(lambda self: self.replanner.plan_start)
    adjuster = property(lambda self: self.adjusting.adjuster)  # None without step adjustment

    def plan_time(self, t: float) -> float:
        """Time into the current plan [s]; held at the end of a late swing."""
        return self.gait.phase_start - self.replanner.plan_start + self.gait.plan_time(t)

    def measured_dcm(self, m: Measurement, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """(xi, xi_dot) (3,) from the measured CoM (eq. 6) and the last commanded VRP (eq. 10)."""
        return self.replanner.measured_dcm(m, tau)

    def __call__(self, t: float, m: Measurement) -> ControlTarget:
        gait = self.gait
        tau_before = self.plan_time(t) if self.replanner.plan is not None else 0.0
        touchdown = False
        for tr in gait.update(t, m.sole_forces[:, 2], m.sole_positions, m.sole_yaws):
            step = self.footsteps.steps[tr.step] if tr.kind != "stop" else None
            i = 0 if step is not None and step.side is Side.LEFT else 1
            if tr.kind == "lift_off":  # from where the foot is, which is where it landed up to slip
                start = FootPose(*m.sole_positions[i], float(m.sole_yaws[i]))
                floor = -math.inf if self.terrain is None else swept_height(self.terrain, start, step.pose,
                                                                            self.footsteps.sole)
                self.swing = SwingTrajectory(start, step.pose, step.ss_duration, self.params.swing, floor)
            elif tr.kind == "touchdown":
                self.log.landings.append(Landing(tr.step, tr.time, tr.timing, step.pose, gait.landed[i]))
                self.swing, touchdown = None, True
        if self.replanner.plan is None or touchdown:
            self.replanner.replan(t, m, tau_before, self.footsteps, gait.step, tuple(gait.landed))
            self.dcm.installed(self.replanner)
        tau = self.plan_time(t)
        if gait.phase is GaitPhase.SINGLE:
            moved = self.adjusting(t, m, tau, gait, self.footsteps, self.swing)
            if moved is not None:
                self.footsteps = gait.footsteps = moved[0]
                self.swing = moved[1]
                tau = self.plan_time(t)  # the moved footsteps' timing
        overrun = gait.overrun(t)
        return self._target(t, self.dcm.reference(self.replanner, tau, m, overrun), tau, overrun, m)

    def _target(self, t: float, dcm: DcmReference, tau: float, overrun: float, m: Measurement) -> ControlTarget:
        gait, p = self.gait, self.replanner.plan
        stance = gait.stance
        sole_z = (float(m.sole_positions[0][2]), float(m.sole_positions[1][2]))
        limits, targets, swing_target, yaws = self.contacts(t, gait, self.footsteps, self.swing, sole_z)
        R = yaw_matrix(mean_yaw(*yaws))
        k = min(int(round(tau / p.dt)), p.n - 1)
        dcm_plan, dcm_rk2 = p.dcm[k], p.extra["dcm_rk2"][k]
        if overrun > 0.0:  # the plans as the late swing extends them (what the metrics compare with)
            w, wd = float(p.omega[k]), float(p.omega_dot[k])
            dcm_plan = extended_single_support(DcmReference(dcm_plan, p.dcm_dot[k], w, wd), overrun).dcm
            dcm_rk2 = extended_single_support(DcmReference(dcm_rk2, p.extra["dcm_dot_rk2"][k], w, wd), overrun).dcm
        info = {"phase": _PHASE_CODE[gait.phase], "step": gait.step, "plan_time": tau,
                "stance": _STANCE_ROW[stance], "vrp": p.vrp[k], "dcm_plan": dcm_plan,
                "dcm_rk2": dcm_rk2, "vrp_rk2": p.extra["vrp_rk2"][k],
                "omega": dcm.omega, "omega_dot": dcm.omega_rate, "swing_target": swing_target,
                "mpc_zmp_outside": self.dcm.mpc_zmp_outside}
        return ControlTarget(dcm, stance, targets, R, R, (limits[0], limits[1]), info)
