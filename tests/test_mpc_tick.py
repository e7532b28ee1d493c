"""The walking tick's generated MPC step (planning/mpc_tick.py) against a truth computed here: the
plan interpolated by np.interp, the measured DCM by eqs. 6 and 10, eq. 19 solved by the numpy
Riccati solver on that window, the reference one period ahead by eq. 18's transition, and the
ZMP's distance outside the support polygon by the numpy rows; on a turning walk over blocks
(heading != 0, omega_dot != 0), at the start, at the phase changes and past the end of the plan."""

import casadi as ca
import numpy as np
import pytest

from tests.walking_fixtures import walk_setup
from tvdcm_ocp.codegen import CodegenOptions, CompiledKernel
from tvdcm_ocp.compiled.planner import plan_with_backend
from tvdcm_ocp.control.reference import Measurement
from tvdcm_ocp.control.walking import WalkingController, WalkingParams
from tvdcm_ocp.control.walking.dcm_source import EveryTickMpc
from tvdcm_ocp.control.walking.records import WalkLog
from tvdcm_ocp.control.walking.variants import SupportRows, preview_variant
from tvdcm_ocp.planning import PlannerParams
from tvdcm_ocp.planning.mpc import solve_mpc
from tvdcm_ocp.planning.mpc_problem import MpcParams, MpcWindow
from tvdcm_ocp.planning.mpc_tick import (WINDOW_ROWS, _round_half_even, _truncate, dcm_ahead_function,
                                         every_tick_mpc_function, plan_segment, support_rows, zmp_outside_function)
from tvdcm_ocp.references.generators import walk_footsteps

N, DT, EDGES, PAD = 30, 0.01, 8, 7  # window, plan period [s], polygon rows, spare samples in the kernel
MPC = MpcParams(horizon=N, vrp_weight=1.0, input_weight=1e-4, terminal_dcm_weight=1e6)
FS = walk_footsteps(3, 0.25, heights=[0.12, 0.12, 0.0], turn_radius=1.2, ds_duration=0.3, ss_duration=0.6,
                    close_feet=True, final_ds_duration=0.3, final_hold=0.2)
PLAN = plan_with_backend(FS, PlannerParams(dt=DT, com_height=0.81, mass=90.0), "numpy", mpc=MPC,
                         dcm0=np.array([0.01, -0.02, 0.8]), dcm_dot0=np.array([0.05, 0.02, 0.0]))
ROWS = SupportRows(PLAN, FS, 0.0)
RK2 = [PLAN.omega[:, None], PLAN.omega_dot[:, None], PLAN.extra["dcm_rk2"], PLAN.extra["dcm_dot_rk2"],
       PLAN.extra["vrp_rk2"]]


@pytest.fixture(scope="module")
def kernel():
    k = CompiledKernel.build(every_tick_mpc_function(N, PLAN.n + PAD, EDGES), CodegenOptions())
    t, plan, support = k.inputs[0][:, 0], k.inputs[1].T, k.inputs[2].T
    t[:] = np.inf
    t[:PLAN.n] = PLAN.t
    plan[:PLAN.n] = np.hstack(RK2)
    support[:] = 0.0
    support[:, 2 * EDGES:3 * EDGES] = 1.0  # padding rows 0 p <= 1
    m = ROWS.g.shape[1]
    support[:PLAN.n, :2 * m] = ROWS.g.reshape(PLAN.n, 2 * m)
    support[:PLAN.n, 2 * EDGES:2 * EDGES + m] = ROWS.h
    support[:PLAN.n, 3 * EDGES:3 * EDGES + 2] = ROWS.moment
    k(n=PLAN.n, dt=DT, q=MPC.vrp_weight, r=MPC.input_weight, f_pos=MPC.terminal_dcm_weight,
      f_vel=MPC.terminal_dcm_velocity_weight)
    return k


def _truth(tau, com, com_velocity, vrp_command, h):
    t = PLAN.t
    omega, omega_dot = np.interp(tau, t, PLAN.omega), np.interp(tau, t, PLAN.omega_dot)
    xi = com + com_velocity / omega  # eq. 6
    known = np.isfinite(vrp_command).all()
    xi_dot = (omega - omega_dot / omega) * (xi - vrp_command) if known else np.zeros(3)  # eq. 10
    times = np.minimum(tau + np.arange(N + 1) * DT, t[-1])
    rows = np.hstack(RK2)
    window = np.stack([np.interp(times, t, rows[:, j]) for j in range(WINDOW_ROWS)], axis=1)  # (N+1, 11)
    w = MpcWindow(window[:, 0], window[:, 1], window[:, 2:5], window[:, 5:8], window[:, 8:11], xi, xi_dot, DT)
    sol = solve_mpc(w, MPC, "riccati")
    u0 = sol.u[0]
    dcm, rate = xi + xi_dot * h + 0.5 * u0 * h * h, xi_dot + u0 * h  # eq. 18, one period, u0 held
    k1 = min(int(np.rint(tau / DT + 1)), PLAN.n - 1)
    c = ROWS.window(np.array([k1, k1]))
    outside = float(c.violation(sol.vrp[:2, :2] - c.moment_offset)[0])
    return dict(omega=window[0, 0], omega_dot=window[0, 1], xi=xi, xi_dot=xi_dot, u=sol.u, vrp=sol.vrp,
                dcm=dcm, rate=rate, outside=outside, window=window, sol=sol)


def _run(kernel, tau, com, com_velocity, vrp_command, h):
    out = kernel.as_dict(kernel(tau=tau, com=com, com_velocity=com_velocity, vrp_command=vrp_command, h=h))
    return {k: np.array(v) for k, v in out.items()}


TAUS = {"start": 0.0, "off_grid": 0.1234, "lift_off": FS.steps[0].ds_duration,
        "touch_down": FS.steps[0].ds_duration + FS.steps[0].ss_duration,
        "window_past_the_end": PLAN.t[-1] - 0.4 * N * DT, "end": PLAN.t[-1], "after_the_end": PLAN.t[-1] + 0.37}


@pytest.mark.parametrize("where", list(TAUS))
def test_the_generated_step_is_the_numpy_sampling_dcm_and_riccati_solve(kernel, where):
    tau = TAUS[where]
    k = int(min(round(tau / DT), PLAN.n - 1))
    com = PLAN.com[k] + [0.012, -0.007, 0.003]
    vel = PLAN.com_dot[k] + [0.04, 0.03, -0.01]
    vrp = PLAN.vrp[k] + [0.01, -0.02, 0.0]
    h = 0.002
    got, want = _run(kernel, tau, com, vel, vrp, h), _truth(tau, com, vel, vrp, h)
    np.testing.assert_allclose(got["window"].T, want["window"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got["xi"][:, 0], want["xi"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got["xi_dot"][:, 0], want["xi_dot"], rtol=0, atol=1e-12)
    # eq. 19 is ill-conditioned: the two windows' 1e-16 differences (np.interp's formula) grow along it
    np.testing.assert_allclose(got["u"].T, want["u"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(got["vrp"][:, :2].T, want["vrp"][:2], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got["vrp"].T, want["vrp"], rtol=0, atol=1e-11)
    ref = got["reference"][:, 0]
    np.testing.assert_allclose(ref[0:3], want["dcm"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref[3:6], want["rate"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ref[6:8], [want["omega"], want["omega_dot"]], rtol=0, atol=1e-12)
    assert got["zmp_outside"][0, 0] == pytest.approx(want["outside"], abs=1e-12)


def test_the_walk_under_test_turns_and_changes_height():
    assert np.ptp(PLAN.omega_dot) > 0.5  # omega_dot != 0: the CoM rises onto the blocks
    yaws = [s.pose.yaw for s in FS.steps]
    assert max(abs(y) for y in yaws) > 0.1  # heading != 0


def test_one_period_ahead_with_h_dt_is_the_mpc_solution_at_its_sample_1(kernel):
    tau = 0.25
    com, vel, vrp = PLAN.com[25] + 0.01, PLAN.com_dot[25], PLAN.vrp[25]
    got = _run(kernel, tau, com, vel, vrp, DT)
    sol = _truth(tau, com, vel, vrp, DT)["sol"]
    np.testing.assert_allclose(got["reference"][0:3, 0], sol.dcm[1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(got["reference"][3:6, 0], sol.dcm_dot[1], rtol=0, atol=1e-12)


def test_before_the_first_command_the_measured_dcm_has_no_velocity(kernel):
    com, vel = PLAN.com[0] + 0.02, PLAN.com_dot[0] + 0.1
    got = _run(kernel, 0.0, com, vel, np.full(3, np.nan), 0.002)
    np.testing.assert_array_equal(got["xi_dot"][:, 0], np.zeros(3))
    np.testing.assert_allclose(got["xi"][:, 0], com + vel / PLAN.omega[0], rtol=0, atol=1e-15)
    assert np.isfinite(got["reference"]).all()


def test_the_zmp_distance_outside_a_square_is_the_distance_to_its_edge():
    f = zmp_outside_function(EDGES)
    g = np.zeros((EDGES, 2))
    g[:4] = [[1, 0], [-1, 0], [0, 1], [0, -1]]
    h = np.ones(EDGES)
    h[:4] = 0.1  # |x|, |y| <= 0.1, padded rows 0 p <= 1
    moment = np.array([0.02, -0.01])
    poly = np.concatenate([g.ravel(), h, moment])
    assert poly.shape == (support_rows(EDGES),)
    assert float(f([0.35 + 0.02, 0.0 - 0.01], poly)) == pytest.approx(0.25, abs=1e-15)  # ZMP at x = 0.35
    assert float(f([0.02, -0.01 - 0.4], poly)) == pytest.approx(0.3, abs=1e-15)
    assert float(f([0.05, 0.05], poly)) == 0.0  # inside


def test_the_rounding_helpers_are_numpys_rint_and_truncation():
    x = ca.MX.sym("x")
    f = ca.Function("r", [x], [_round_half_even(x), _truncate(x)])
    for v in (0.5, 1.5, 2.5, -0.5, -1.5, 2.4999999, 2.5000001, 3.0, -2.7, 0.0, 101.5, 7.2):
        r, t = (float(o) for o in f(v))
        assert r == np.rint(v) and t == float(np.asarray(v).astype(int)), v


def test_the_one_period_law_is_eq_18_with_the_input_held():
    xi, xi_dot, u0, h = np.array([0.1, -0.2, 0.8]), np.array([0.3, 0.1, -0.05]), np.array([2.0, -1.0, 0.5]), 0.004
    dcm, rate = (np.asarray(o).ravel() for o in dcm_ahead_function()(xi, xi_dot, u0, h))
    # xi(t) = xi + xi_dot t + u0 t^2 / 2 solves xi'' = u0: its value and slope at t = h
    np.testing.assert_allclose(dcm, xi + xi_dot * h + u0 * h**2 / 2, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rate, xi_dot + u0 * h, rtol=0, atol=1e-15)


def test_a_plan_longer_than_the_kernel_rebuilds_it_and_gives_the_same_reference():
    setup = walk_setup(n_steps=2)
    params = WalkingParams(setup.walking.planner, setup.walking.mpc, replan="every_tick",
                           codegen=setup.walking.codegen)
    fs = setup.footsteps
    walker = WalkingController(fs, params, control_period=0.002)
    com = 0.5 * (fs.initial_left.position + fs.initial_right.position) + [0.01, 0.0, 0.81]
    m = Measurement(com, np.array([0.02, 0.01, 0.0]), np.array([fs.initial_left.position, fs.initial_right.position]),
                    np.zeros(2), np.array([[0.0, 0.0, 450.0], [0.0, 0.0, 450.0]]), np.array([0.0, 0.0, 0.0]))
    walker(0.0, m)
    small = EveryTickMpc(params, preview_variant(params, WalkLog()), WalkLog(), 0.002, params.mpc.horizon + 1)
    small.installed(walker.replanner)
    assert small.capacity < walker.plan.n
    for tau in (0.0, 0.1234, 0.5):
        a = walker.dcm.reference(walker.replanner, tau, m)
        b = small.reference(walker.replanner, tau, m)
        np.testing.assert_array_equal(a.dcm, b.dcm)
        np.testing.assert_array_equal(a.dcm_rate, b.dcm_rate)
        assert (a.omega, a.omega_rate) == (b.omega, b.omega_rate)
        assert walker.dcm.mpc_zmp_outside == small.mpc_zmp_outside
    assert walker.plan.n <= small.capacity < walker.plan.n + 128


def test_the_segment_is_the_samplers_searchsorted_rule_on_and_between_the_grid_points():
    t_sym, n_sym, tau_sym, dt_sym = ca.MX.sym("t", PLAN.n + PAD), ca.MX.sym("n"), ca.MX.sym("tau"), ca.MX.sym("dt")
    f = ca.Function("segment", [t_sym, n_sym, tau_sym, dt_sym], list(plan_segment(t_sym, n_sym, tau_sym, dt_sym)))
    t = np.concatenate([PLAN.t, np.full(PAD, np.inf)])
    grid = PLAN.t
    taus = np.concatenate([grid, np.nextafter(grid, -np.inf), np.nextafter(grid, np.inf), grid + 0.5 * DT,
                           [-0.3, -1e-12, grid[-1] + 1e-12, grid[-1] + 2.0]])
    for tau in taus:
        i, s = (float(o) for o in f(t, PLAN.n, tau, DT))
        if tau <= grid[0]:
            want = (0, 0.0)
        elif tau >= grid[-1]:
            want = (PLAN.n - 2, 1.0)
        else:  # PlanSampler._segment
            j = int(np.searchsorted(grid, tau, side="right") - 1)
            want = (j, (tau - grid[j]) / (grid[j + 1] - grid[j]))
        assert (i, s) == want, tau
