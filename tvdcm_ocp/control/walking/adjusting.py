"""The walking controller's step adjustment, tick by tick: predict the DCM offset at touch-down
(:mod:`.touchdown`); past the trigger, move the next footholds and shorten the swing (the search
of :mod:`.step_adjustment`), update the walk's footsteps (:mod:`.footstep_update`), re-plan the
preview and retarget the swing."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.control.reference import Measurement
from tvdcm_ocp.control.walking.footstep_update import adjusted_plan, preview
from tvdcm_ocp.control.walking.gait import GaitStateMachine
from tvdcm_ocp.control.walking.params import WalkingParams
from tvdcm_ocp.control.walking.records import StepAdjustment, WalkLog
from tvdcm_ocp.control.walking.replanner import PreviewReplanner
from tvdcm_ocp.control.walking.step_adjustment import StepAdjuster, points_across
from tvdcm_ocp.control.walking.swing import RetargetedSwing, SwingTrajectory, swept_height
from tvdcm_ocp.control.walking.touchdown import Prediction, TouchdownQuery, predict_touchdown
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.capture import RateIntegral, foot_sensitivity
from tvdcm_ocp.planning.plan import Plan
from tvdcm_ocp.references.footsteps import FootPose, FootstepPlan, Side
from tvdcm_ocp.references.terrain import Terrain


class _OmegaMemo:
    """A value computed from a plan's omega(t) over its first ``upto`` samples and a key, kept
    while a new plan brings the same omega to the bit and the same key (a step adjustment moves
    footholds but keeps the timing and heights, hence omega): the numbers it compares, it owns."""

    def __init__(self):
        self.key, self.omega, self.omega_dot, self.value = None, None, None, None

    def get(self, plan: Plan, upto: int, key, compute):
        if not (key == self.key and np.array_equal(self.omega, plan.omega[:upto])
                and np.array_equal(self.omega_dot, plan.omega_dot[:upto])):
            self.key, self.value = key, compute()
            self.omega, self.omega_dot = plan.omega[:upto].copy(), plan.omega_dot[:upto].copy()
        return self.value


@dataclass(frozen=True)
class _Tick:
    """One single-support tick's context: walk time t [s], footstep j, time into its single
    support [s], its current duration [s], the swinging side and the stance foot."""

    t: float
    j: int
    elapsed: float
    ss_now: float
    side: Side
    stance: FootPose


class StepAdjusting:
    """Runs each single-support tick (see the module doc); the walk's footsteps and swing it
    changes are returned to the controller, which owns them. ``adjuster``: the search."""

    def __init__(self, params: WalkingParams, nominal: FootstepPlan, terrain: Terrain | None,
                 replanner: PreviewReplanner, log: WalkLog):
        self.params, self.nominal, self.terrain, self.replanner, self.log = params, nominal, terrain, replanner, log
        self.adjuster = StepAdjuster(params.step_adjustment, nominal.sole, params.codegen)
        self._rate, self._sensitivity = _OmegaMemo(), _OmegaMemo()
        self._adjusting = -1  # the footstep whose adjustment has started

    def __call__(self, t: float, m: Measurement, tau: float, gait: GaitStateMachine, footsteps: FootstepPlan,
                 swing: SwingTrajectory) -> tuple[FootstepPlan, RetargetedSwing] | None:
        """(footsteps, swing) when this tick moved the footholds, else None."""
        start = time.perf_counter()
        p, plan, j = self.params.step_adjustment, self.replanner.plan, gait.step
        elapsed = gait.phase_time(t)
        ss_now = footsteps.steps[j].ss_duration
        if ss_now - elapsed < p.freeze:
            return None
        side = gait.swing_side
        tick = _Tick(t, j, elapsed, ss_now, side, gait.landed[1 if side is Side.LEFT else 0])
        prediction = self._predict(tick, m, tau, plan)
        now = prediction.now
        self.log.capture_log.append((t, math.hypot(*prediction.error), math.hypot(*now),
                                     math.hypot(*prediction.constant_omega)))
        if self._adjusting != j and math.hypot(*now) <= p.trigger:
            return None
        if points_across(now, tick.stance, side, p.across):
            self._record(tick, now, (), ss_now, math.nan, "", 0, start,
                         "refused: the DCM heads beyond the stance foot (no crossing): balance only")
            return None
        self._adjusting = j
        return self._search(tick, prediction, footsteps, gait, swing, start)

    def _predict(self, tick: _Tick, m: Measurement, tau: float, plan: Plan) -> Prediction:
        ds = self.replanner.preview.steps[0].ds_duration
        nominal_ss = self.nominal.steps[tick.j].ss_duration
        upto = min(int((ds + max(tick.ss_now, nominal_ss)) / plan.dt) + 3, plan.n)  # latest touch-down
        rate = self._rate.get(plan, upto, upto, lambda: RateIntegral(plan.t[:upto], plan.omega[:upto],
                                                                      plan.omega_dot[:upto]))
        (cx, cy, _), (vx, vy, _) = m.com.tolist(), m.com_velocity.tolist()
        query = TouchdownQuery(tau, ds, tick.ss_now, tick.elapsed, nominal_ss, self.replanner.omega_now(tau)[0],
                               (cx, cy), (vx, vy), tick.stance)
        return predict_touchdown(plan.extra["dcm_rk2"], plan.extra["vrp_rk2"], plan.dt, rate, query,
                                 self.nominal.sole, self.params.step_adjustment)

    def _touchdown_sensitivity(self, k: int) -> np.ndarray:
        """b (F,) of the current plan's DCM at sample k to each foot of its preview."""
        plan, steps = self.replanner.plan, self.replanner.preview
        timing = tuple(d for s in steps.steps for d in (s.ds_duration, s.ss_duration)) + (
            steps.final_ds_duration, steps.final_hold)  # with omega, all the sensitivity depends on
        return self._sensitivity.get(plan, plan.n, (k, timing, plan.dt), lambda: foot_sensitivity(
            steps, plan.t, plan.omega, plan.omega_dot, plan.dt, k, self.params.planner.zmp))

    def _search(self, tick: _Tick, prediction: Prediction, footsteps: FootstepPlan, gait: GaitStateMachine,
                swing: SwingTrajectory, start: float):
        p, plan, j = self.params.step_adjustment, self.replanner.plan, tick.j
        k = min(int(round((self.replanner.preview.steps[0].ds_duration + tick.ss_now) / plan.dt)), plan.n - 1)
        b = self._touchdown_sensitivity(k)
        foot2 = footsteps.steps[j + 1].pose if len(self.replanner.preview.steps) > 1 and p.steps == 2 else None
        feet = (footsteps.steps[j].pose, foot2)
        nominal1 = self.nominal.steps[j].pose
        prior = [feet[0].x - nominal1.x, feet[0].y - nominal1.y, 0.0, 0.0]  # offsets already applied [m]
        if foot2 is not None:
            nominal2 = self.nominal.steps[j + 1].pose
            prior[2:] = [foot2.x - nominal2.x, foot2.y - nominal2.y]
        qp_start = time.perf_counter()
        best, n_qps, reason = self.adjuster.solve(tick.stance, tick.side, feet, prior,
                                                  (float(b[2]), float(b[3]) if foot2 is not None else 0.0),
                                                  prediction.candidates, self.terrain)
        qp_time = time.perf_counter() - qp_start
        if best is None:
            self._record(tick, prediction.now, (), tick.ss_now, math.nan, "", n_qps, start, f"refused: {reason}",
                         qp_time)
            return None
        _, x, residual, duration, surface = best
        x = x.tolist()  # floats: the footholds are plain numbers
        if max(abs(x[0]), abs(x[1]), abs(x[2]), abs(x[3]), abs((duration - tick.ss_now) * 10.0)) < p.min_change:
            return None
        poses = (FootPose(feet[0].x + x[0], feet[0].y + x[1], surface.height, feet[0].yaw),)
        shift = {tick.side: x[:2]}
        if foot2 is not None:
            poses += (FootPose(foot2.x + x[2], foot2.y + x[3], foot2.z, foot2.yaw),)
            shift[tick.side.other] = x[2:]
        try:
            moved = adjusted_plan(footsteps, j, poses, duration, shift, self.terrain)
            steps = preview(moved, j, tuple(gait.landed), self.params.preview_steps, self.replanner.preview.duration)
        except ConfigError as exc:  # soles that would overlap, a hold that would go negative
            self._record(tick, prediction.now, poses, duration, residual, surface.name, n_qps, start,
                         f"refused: {exc.reason}", qp_time)
            return None
        retargeted = self._retarget(swing, tick.elapsed, poses[0], duration)
        replan_start = time.perf_counter()
        self.replanner.replan_moved(steps)  # the polygon diagnostics keep the touch-down's rows
        self._record(tick, prediction.now, poses, duration, residual, surface.name, n_qps, start, "adjusted",
                     qp_time, time.perf_counter() - replan_start)
        return moved, retargeted

    def _retarget(self, swing: SwingTrajectory, elapsed: float, target: FootPose, duration: float) -> RetargetedSwing:
        """The swing from where it is now to ``target``, landing after ``duration`` [s] of single
        support, clearing what lies ahead of it."""
        now = swing(elapsed)
        floor = -math.inf
        if self.terrain is not None:
            floor = swept_height(self.terrain, FootPose(*now.position, now.yaw), target, self.nominal.sole)
        return RetargetedSwing(now, elapsed, target, duration, self.params.swing, max(floor, swing.floor))

    def _record(self, tick: _Tick, offset, poses, duration, residual, surface, n_qps, start, status,
                qp_time=0.0, replan_time=0.0):
        self.log.adjustment(StepAdjustment(tick.t, tick.j, np.asarray(offset, dtype=float), poses, duration, residual,
                                           surface, n_qps, time.perf_counter() - start, status, qp_time, replan_time))


class NoStepAdjustment:
    """``walking.step_adjustment.enabled: false``: the footholds stay as planned."""

    adjuster = None

    def __call__(self, t, m, tau, gait, footsteps, swing) -> None:
        return None

