"""The step adjustment's touch-down prediction (control/walking/touchdown.py) against eq. 10 worked out
in the test in matrix form, and the controller's value-keyed memo of what depends on omega(t)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tvdcm_ocp.compiled.planner import CompiledPlanner
from tvdcm_ocp.control.walking.adjusting import _OmegaMemo
from tvdcm_ocp.control.walking.params import StepAdjustmentParams
from tvdcm_ocp.control.walking.touchdown import TouchdownQuery, predict_touchdown
from tvdcm_ocp.planning.capture import RateIntegral
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.planner import PlannerParams
from tvdcm_ocp.references.footsteps import FootPose, Footstep, SoleGeometry
from tvdcm_ocp.references.generators import walk_footsteps

SOLE = SoleGeometry(0.1, 0.12, 0.13)


@pytest.fixture(scope="module")
def plan():
    """A plan up a 0.08 m step (omega_dot != 0), its window blended from an offset DCM."""
    flat = walk_footsteps(3, 0.25, ds_duration=0.3, ss_duration=0.9, final_hold=0.5)
    steps = tuple(Footstep(s.side, dataclasses.replace(s.pose, z=0.08 if i >= 1 else 0.0), s.ds_duration,
                           s.ss_duration) for i, s in enumerate(flat.steps))
    footsteps = dataclasses.replace(flat, steps=steps, sole=SOLE)
    params = PlannerParams(dt=0.005, com_height=0.81)
    plan = CompiledPlanner.for_footsteps(footsteps, params, MpcParams(horizon=40)).plan(
        footsteps, params, dcm0=np.array([0.02, 0.01, 0.81]), dcm_dot0=np.array([0.05, -0.02, 0.0]))
    assert np.ptp(plan.omega[:400]) > 1e-3 and np.abs(plan.omega_dot[:400]).max() > 1e-2  # time-varying omega
    return plan


def _interp(plan, a, t):
    return np.array([np.interp(t, plan.t, a[:, 0]), np.interp(t, plan.t, a[:, 1])])


def _phi(plan, tau, end):
    """exp(int_tau^end s dt), s = omega - omega_dot / omega linear between samples: the trapezoid rule
    on the samples and both ends is exact."""
    s = plan.omega - plan.omega_dot / plan.omega
    grid = np.concatenate(([tau], plan.t[(plan.t > tau) & (plan.t < end)], [end]))
    v = np.interp(grid, plan.t, s)
    return math.exp(np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(grid)))


def _offset(e, phi, zmp, stance, share):
    """e(T) = Phi e - (Phi - 1) R dr, dr the CoP offset in the stance frame clipped to share of the
    way from the planned ZMP to the sole's edges, the one that cancels e(T) if it can."""
    R = np.array([[math.cos(stance.yaw), -math.sin(stance.yaw)], [math.sin(stance.yaw), math.cos(stance.yaw)]])
    zl = R.T @ (zmp - [stance.x, stance.y])
    low = np.minimum(share * (np.array([-SOLE.heel, -SOLE.width / 2]) - zl), 0.0)
    high = np.maximum(share * (np.array([SOLE.toe, SOLE.width / 2]) - zl), 0.0)
    if phi <= 1.0:
        return phi * e
    dr = np.clip(R.T @ e * phi / (phi - 1.0), low, high)
    return phi * e - (phi - 1.0) * (R @ dr)


@pytest.mark.parametrize("seed", range(8))
def test_every_candidate_step_time_predicts_eq_10s_dcm_at_its_touchdown(plan, seed):
    rng = np.random.default_rng(seed)
    params = StepAdjustmentParams(enabled=True, timings=int(rng.integers(1, 7)), cop_share=rng.uniform(0.0, 1.0),
                                  time_weight=rng.uniform(0.1, 2.0))
    elapsed = rng.uniform(0.0, 0.75)
    ss_now = rng.choice([0.9, rng.uniform(max(0.55, elapsed + 0.12), 0.9)])  # the controller's freeze: 0.12 s
    stance = FootPose(*rng.uniform(-0.1, 0.4, 2), 0.0, rng.uniform(-0.6, 0.6))
    q = TouchdownQuery(tau=0.3 + elapsed, ds=0.3, ss_now=ss_now, elapsed=elapsed, nominal_ss=0.9,
                       omega=rng.uniform(3.2, 3.8), com=tuple(rng.uniform(-0.1, 0.4, 2)),
                       com_velocity=tuple(rng.uniform(-0.8, 0.8, 2)), stance=stance)
    rate = RateIntegral(plan.t[:400], plan.omega[:400], plan.omega_dot[:400])
    got = predict_touchdown(plan.extra["dcm_rk2"], plan.extra["vrp_rk2"], plan.dt, rate, q, SOLE, params)

    xi = np.array(q.com) + np.array(q.com_velocity) / q.omega  # eq. 6
    e = xi - _interp(plan, plan.extra["dcm_rk2"], q.tau)
    zmp = _interp(plan, plan.extra["vrp_rk2"], q.tau)
    np.testing.assert_allclose(got.error, e, rtol=0, atol=1e-13)
    touchdown = q.ds + q.ss_now
    np.testing.assert_allclose(got.now, _offset(e, _phi(plan, q.tau, touchdown), zmp, stance, params.cop_share),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(got.constant_omega, _offset(e, math.exp(q.omega * (touchdown - q.tau)), zmp, stance,
                                                           params.cop_share), rtol=0, atol=1e-12)
    shortest = max(params.min_swing, min(q.ss_now, q.elapsed + params.min_remaining))
    durations = [0.9] if shortest >= 0.9 or params.timings == 1 else np.linspace(shortest, 0.9, params.timings)
    assert len(got.candidates) == len(durations)
    nominal = _interp(plan, plan.extra["dcm_rk2"], touchdown)
    for c, d in zip(got.candidates, durations):
        dcm = _interp(plan, plan.extra["dcm_rk2"], q.ds + d) + _offset(e, _phi(plan, q.tau, q.ds + d), zmp, stance,
                                                                       params.cop_share)
        assert c.duration == pytest.approx(d, abs=1e-15)
        np.testing.assert_allclose(c.dcm, dcm, rtol=0, atol=1e-12)
        np.testing.assert_allclose(c.offset, dcm - nominal, rtol=0, atol=1e-12)
        assert c.time_cost == pytest.approx(params.time_weight * (0.9 - d) ** 2, rel=1e-12, abs=1e-15)


def test_what_depends_on_omega_is_recomputed_when_a_plan_buffer_changes_in_place(plan):
    """A planner may write a new plan into the buffer of an old one: the memo compares the values
    it copied, not the arrays' identity."""
    class Grid:
        def __init__(self, omega, omega_dot):
            self.omega, self.omega_dot = omega, omega_dot

    omega, omega_dot = plan.omega[:300].copy(), plan.omega_dot[:300].copy()
    grid, memo, calls = Grid(omega, omega_dot), _OmegaMemo(), []

    def compute():
        calls.append(1)
        return float(grid.omega.sum())

    first = memo.get(grid, 300, "k", compute)
    assert memo.get(Grid(omega.copy(), omega_dot.copy()), 300, "k", compute) == first and len(calls) == 1
    omega[17] += 1e-12  # the same arrays, overwritten
    assert memo.get(grid, 300, "k", compute) != first and len(calls) == 2
    memo.get(grid, 300, "other key", compute)
    omega_dot[3] = -omega_dot[3] - 1.0
    memo.get(grid, 300, "other key", compute)
    assert len(calls) == 4
