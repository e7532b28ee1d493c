"""The step adjustment's decision path in C (control/walking/step_decision.c) against its Python
reference, to the bit: the touch-down prediction, the search with its ranking and checks, the
adjusted footsteps and preview; and a pushed walk that recovers the same way on either path."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from tvdcm_ocp.codegen import CodegenOptions
from tvdcm_ocp.compiled.planner import CompiledPlanner
from tvdcm_ocp.control.walking import step_adjustment
from tvdcm_ocp.control.walking.footstep_update import adjusted_plan, preview
from tvdcm_ocp.control.walking.step_adjustment import StepAdjuster, StepAdjustmentParams, predict_touchdown
from tvdcm_ocp.control.walking.step_decision import candidate_tuples
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.planning.capture import RateIntegral
from tvdcm_ocp.planning.mpc_problem import MpcParams
from tvdcm_ocp.planning.planner import PlannerParams
from tvdcm_ocp.references.footsteps import FootPose, Side, SoleGeometry
from tvdcm_ocp.references.generators import walk_footsteps
from tvdcm_ocp.references.terrain import Box, Terrain

SOLE = SoleGeometry(0.1, 0.12, 0.13)
BLOCKS = Terrain((Box((0.45, -0.12), (0.30, 0.30), 0.1, yaw=math.radians(15), name="block"),
                  Box((0.30, 0.20), (0.40, 0.25), 0.05, name="slab"),
                  Box((0.75, -0.10), (0.12, 1.5), 0.08, name="beam")), 1.0)


@pytest.fixture(scope="module")
def adjusters():
    """(compiled, Python) adjusters for one and two adjusted footholds."""
    out = {}
    for steps in (1, 2):
        p = StepAdjustmentParams(enabled=True, steps=steps, timings=5, surface_margin=0.02)
        compiled = StepAdjuster(p, SOLE, CodegenOptions())
        assert compiled.compiled is not None, "no C compiler: the compiled decision path is not built"
        out[steps] = compiled
    return out


@pytest.fixture(scope="module")
def plan_and_rate():
    footsteps = walk_footsteps(3, 0.25, ds_duration=0.3, ss_duration=0.9, final_hold=0.5)
    footsteps = dataclasses.replace(footsteps, sole=SOLE)
    params = PlannerParams(dt=0.005, com_height=0.81)
    plan = CompiledPlanner.for_footsteps(footsteps, params, MpcParams(horizon=40)).plan(
        footsteps, params, dcm0=np.array([0.02, 0.01, 0.81]), dcm_dot0=np.array([0.05, -0.02, 0.0]))
    return plan, RateIntegral(plan.t[:400], plan.omega[:400], plan.omega_dot[:400])


def _values(rng, timings=5):
    tau, elapsed = rng.uniform(0.3, 1.0), rng.uniform(0.0, 0.85)
    ss_now = rng.choice([0.9, rng.uniform(0.5, 0.9)])
    return (tau, 0.3, ss_now, elapsed, 0.9, rng.uniform(3.2, 3.8), *rng.uniform(-0.1, 0.4, 2), *rng.uniform(-0.8, 0.8, 2),
            rng.uniform(0.0, 0.3), rng.uniform(-0.15, 0.15), rng.uniform(-0.4, 0.4), SOLE.heel, SOLE.toe, SOLE.width,
            rng.uniform(0.0, 1.0), 0.5, 0.2, timings, rng.uniform(0.0, 2.0), 0.005)


def test_the_compiled_prediction_is_the_python_one_to_the_bit(adjusters, plan_and_rate):
    plan, rate = plan_and_rate
    rng = np.random.default_rng(4)
    singles = 0
    for timings in (1, 3, 5):
        compiled = StepAdjuster(StepAdjustmentParams(enabled=True, timings=timings), SOLE).compiled
        for _ in range(60):
            values = _values(rng, timings)
            head, flat = compiled.predict(plan, rate, values)
            (error, now, const), candidates = predict_touchdown(plan.extra["dcm_rk2"], plan.extra["vrp_rk2"], rate,
                                                                values)
            assert head[:6] == (*error, *now, *const)
            assert candidate_tuples(flat) == [(d, tuple(e), c, tuple(p)) for d, e, c, p in candidates]
            singles += len(candidates) == 1
    assert singles >= 20  # late in a swing, or one timing: only the nominal touch-down


def _solve_both(adj, rng, terrain, plan_and_rate):
    plan, rate = plan_and_rate
    stance = FootPose(rng.uniform(-0.05, 0.05), 0.1 + rng.uniform(-0.02, 0.02), 0.0, rng.uniform(-0.2, 0.2))
    foot1 = FootPose(rng.uniform(0.15, 0.4), -0.1 + rng.uniform(-0.05, 0.05), 0.0, rng.uniform(-0.2, 0.2))
    foot2 = FootPose(foot1.x + 0.25, 0.1, 0.0, 0.0) if rng.uniform() < 0.8 else None
    values = list(_values(rng))
    values[10:13] = stance.x, stance.y, stance.yaw
    _, flat = adj.compiled.predict(plan, rate, tuple(values))
    prior = list(rng.uniform(-0.03, 0.03, 4))
    b = (rng.uniform(0.3, 0.9), rng.uniform(0.0, 0.4))
    args = (stance, Side.RIGHT, (foot1, foot2), prior, b)
    return adj.solve_compiled(*args, flat, terrain), adj.solve(*args, candidate_tuples(flat), terrain)


@pytest.mark.parametrize("steps", [1, 2])
def test_the_compiled_search_ranks_and_checks_as_the_python_one(adjusters, plan_and_rate, steps):
    """The same foothold, cost, residual, step time and surface, or the same refusal, over random
    states on flat ground and among blocks (one too narrow to stand on, one yawed)."""
    adj, rng = adjusters[steps], np.random.default_rng(steps)
    kinds = set()
    for terrain in (None, BLOCKS):
        for _ in range(60):
            (a, n_a, why_a), (b, n_b, why_b) = _solve_both(adj, rng, terrain, plan_and_rate)
            assert n_a == n_b and why_a == why_b
            assert (a is None) == (b is None)
            if a is None:
                kinds.add(why_a.split(":")[0].split(" ")[0])
                continue
            assert a[0] == b[0] and np.array_equal(a[1], b[1]) and a[2] == b[2] and a[3] == b[3]
            assert a[4].name == b[4].name and a[4].height == b[4].height
            kinds.add(a[4].name)
    assert {"ground", "the"} <= kinds and any(k.startswith(("block", "slab")) for k in kinds), kinds


def _adjust_both(compiled, footsteps, step, poses, duration, shift, terrain, landed, n, total):
    def python():
        walk = adjusted_plan(footsteps, step, poses, duration, shift, terrain)
        return walk, preview(walk, step, landed, n, total)

    outcomes = []
    for build in (lambda: compiled.adjusted(footsteps, step, poses, duration, shift, terrain, landed, n, total),
                  python):
        try:
            outcomes.append(build())
        except ConfigError as exc:
            outcomes.append(str(exc))
    return outcomes


def test_the_compiled_footstep_update_gives_the_python_plans_or_the_same_error(adjusters):
    """adjusted_plan + preview against their C: random moves of the next footholds (some onto the
    other foot, some making the hold negative), later footsteps shifted where they still land flat."""
    compiled = adjusters[2].compiled
    rng = np.random.default_rng(7)
    walk = walk_footsteps(6, 0.25, 0.2, ds_duration=0.3, ss_duration=0.9, final_hold=0.4)
    walk = dataclasses.replace(walk, sole=SOLE)
    errors, plans = set(), 0
    for terrain in (None, Terrain((), 1.0), BLOCKS):
        for _ in range(80):
            j = int(rng.integers(0, len(walk.steps)))
            two = j + 1 < len(walk.steps) and rng.uniform() < 0.7
            landed = [walk.initial_left, walk.initial_right]
            for s in walk.steps[:j]:
                landed[0 if s.side is Side.LEFT else 1] = s.pose
            landed = tuple(FootPose(p.x + rng.normal(0, 0.01), p.y + rng.normal(0, 0.01), p.z, p.yaw) for p in landed)
            x = rng.normal(0, 0.08, 4) * (3.0 if rng.uniform() < 0.2 else 1.0)
            s1 = walk.steps[j].pose
            poses = (FootPose(s1.x + x[0], s1.y + x[1], 0.0, s1.yaw),)
            shift = {walk.steps[j].side: x[:2]}
            if two:
                s2 = walk.steps[j + 1].pose
                poses += (FootPose(s2.x + x[2], s2.y + x[3], s2.z, s2.yaw),)
                shift[walk.steps[j].side.other] = x[2:]
            duration = rng.uniform(0.5, 0.9)
            total = rng.uniform(3.0, 4.0) if rng.uniform() < 0.8 else 1.0  # 1 s: a negative hold
            c, p = _adjust_both(compiled, walk, j, poses, duration, shift, terrain, landed, 3, total)
            assert c == p
            if isinstance(c, str):
                errors.add(c.split(":")[0].split("[")[0])
            else:
                plans += 1
    assert plans >= 60 and {"footsteps.steps", "footsteps.final_hold"} <= errors, errors


def _pushed_walk():
    from tvdcm_ocp.experiments.walk_pushes import aimed, phase_start
    from tvdcm_ocp.sim.loop import Push
    from tvdcm_ocp.sim.walking import simulate_walk
    from walking_fixtures import walk_setup

    setup = walk_setup(n_steps=2, stride=0.25, replan="every_tick")
    start, length = phase_start(setup.footsteps, 1, "single")
    push = Push(start + 0.5 * length, aimed("forward", 0.6, 0.0, setup.footsteps.steps[1].side))
    walking = dataclasses.replace(setup.walking, codegen=CodegenOptions(),
                                  step_adjustment=StepAdjustmentParams(enabled=True))
    return simulate_walk(dataclasses.replace(setup, walking=walking, pushes=(push,)))


@pytest.mark.slow
def test_a_pushed_walk_recovers_the_same_way_on_the_compiled_and_the_python_decision_path(monkeypatch):
    compiled = _pushed_walk()
    monkeypatch.setattr(step_adjustment.CompiledStepDecision, "build", classmethod(lambda cls, *a, **k: None))
    python = _pushed_walk()
    assert python.controller.adjuster.compiled is None and compiled.controller.adjuster.compiled is not None
    assert sum(a.status == "adjusted" for a in compiled.controller.adjustments) > 0
    for key in ("com", "tau", "dcm_ref", "vrp_cmd", "foot_pos"):
        assert np.array_equal(compiled.loop.log[key], python.loop.log[key]), key
    assert compiled.controller.capture_log == python.controller.capture_log
    assert compiled.controller.footsteps == python.controller.footsteps


@pytest.mark.slow
def test_the_compiled_foot_sensitivity_is_the_python_one_to_the_bit(adjusters):
    """b of planning.capture.foot_sensitivity (itself checked against finite differences of the
    planner in test_capture) at every kind of sample: early, in a swing, in the hold, the last."""
    compiled = adjusters[2].compiled
    params = PlannerParams(dt=0.005, com_height=0.81)
    from tvdcm_ocp.planning.capture import foot_sensitivity

    compared = 0
    for n_steps, hold in ((3, 0.5), (2, 0.0), (5, 0.2)):
        footsteps = dataclasses.replace(walk_footsteps(n_steps, 0.25, ds_duration=0.3, ss_duration=0.8,
                                                       final_hold=hold), sole=SOLE)
        plan = CompiledPlanner.for_footsteps(footsteps, params, MpcParams(horizon=40)).plan(footsteps, params)
        for k in (0, 1, 37, plan.n // 2, plan.n - 2, plan.n - 1):
            expected = foot_sensitivity(footsteps, plan.t, plan.omega, plan.omega_dot, plan.dt, k, params.zmp)
            assert compiled.sensitivity(footsteps, plan, k, params.zmp) == tuple(expected.tolist())
            compared += 1
    assert compared == 18


def test_footholds_built_without_the_constructor_equal_the_constructors():
    from tvdcm_ocp.references.footsteps import Footstep, footstep_of, pose_of

    pose, step = pose_of(0.3, -0.1, 0.05, 0.2), footstep_of(Side.LEFT, FootPose(0.0, 0.1, 0.0, 0.0), 0.3, 0.9)
    assert pose == FootPose(0.3, -0.1, 0.05, 0.2) and hash(pose) == hash(FootPose(0.3, -0.1, 0.05, 0.2))
    assert step == Footstep(Side.LEFT, FootPose(0.0, 0.1, 0.0, 0.0), 0.3, 0.9)
    with pytest.raises(dataclasses.FrozenInstanceError):
        pose.x = 1.0


def test_a_terrain_crowded_with_blocks_in_reach_is_searched_on_the_python_path_with_the_same_choice(
        adjusters, plan_and_rate):
    from tvdcm_ocp.control.walking.step_decision import MAX_SURFACES

    crowd = Terrain(tuple(Box((0.1 * (i % 10) - 0.3, 0.1 * (i // 10) - 0.4), (0.06, 0.06), 0.02, name="stud")
                          for i in range(MAX_SURFACES + 6)), 1.0)
    adj, rng = adjusters[2], np.random.default_rng(11)
    for _ in range(3):
        (a, n_a, why_a), (b, n_b, why_b) = _solve_both(adj, rng, crowd, plan_and_rate)
        assert len(adj._near[3]) > MAX_SURFACES and n_a == n_b and why_a == why_b and (a is None) == (b is None)
        if a is not None:
            assert a[0] == b[0] and np.array_equal(a[1], b[1]) and a[4].name == b[4].name
