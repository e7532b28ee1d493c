"""The classic planners of tvdcm_ocp.planning.baselines against independent truths: scipy's Riccati
solution, step responses, a dense QP built and certified here, the closed-form DCM, LIPM identities."""

import math

import numpy as np
import pytest
import scipy.linalg

from tvdcm_ocp.planning.baselines import (CartTable, LinearMpc, LmpcParams, PlannerMethod, PreviewParams,
                                          make_planner, preview_gains, preview_trajectory, solve_dare)
from tvdcm_ocp.planning.baselines.lmpc_planner import samples_per_period
from tvdcm_ocp.planning.planner import PlannerParams, plan_from_references
from tvdcm_ocp.planning.support_polygon import phase_rows
from tvdcm_ocp.references.footsteps import Side
from tvdcm_ocp.references.generators import walk_footsteps
from tvdcm_ocp.references.sampled import References
from tvdcm_ocp.errors import ConfigError

G = 9.81


def _augmented(dt, zc):
    """Katayama's augmented cart-table, written out here from the model's definition."""
    a = np.array([[1, dt, dt * dt / 2], [0, 1, dt], [0, 0, 1]])
    b = np.array([[dt**3 / 6], [dt * dt / 2], [dt]])
    c = np.array([[1, 0, -zc / G]])
    at = np.block([[np.eye(1), c @ a], [np.zeros((3, 1)), a]])
    bt = np.vstack([c @ b, b])
    return at, bt


@pytest.mark.parametrize("dt, zc, qe, qx, r", [(0.005, 0.85, 1.0, 0.0, 1e-6), (0.01, 1.0, 1.0, 0.0, 1e-8),
                                                (0.005, 0.62, 3.0, 0.5, 2e-6)])
def test_the_doubling_riccati_solution_equals_scipys_schur_solution(dt, zc, qe, qx, r):
    at, bt = _augmented(dt, zc)
    q = np.diag([qe, qx, qx, qx])
    mine = solve_dare(at, bt, q, np.array([[r]]))
    truth = scipy.linalg.solve_discrete_are(at, bt, q, np.array([[r]]))
    assert np.max(np.abs(mine - truth)) <= 1e-9 * np.max(np.abs(truth))


def test_preview_gains_equal_those_built_from_scipys_riccati_solution():
    dt, zc, params = 0.005, 0.78, PreviewParams(preview_time=1.2, zmp_weight=2.0, jerk_weight=3e-6)
    gains = preview_gains(CartTable(dt, zc), params)
    at, bt = _augmented(dt, zc)
    p = scipy.linalg.solve_discrete_are(at, bt, np.diag([2.0, 0, 0, 0]), np.array([[3e-6]]))
    s = 3e-6 + (bt.T @ p @ bt).item()
    k = (bt.T @ p @ at).ravel() / s
    ac = at - bt @ k[None, :]
    gp, x = [], p @ np.array([1.0, 0, 0, 0])
    for _ in range(240):
        gp.append(-(bt.ravel() @ x) / s)
        x = ac.T @ x
    assert gains.gp.size == 240
    assert abs(gains.gi - k[0]) <= 1e-9 * abs(k[0])
    np.testing.assert_allclose(gains.gx, k[1:], rtol=1e-9, atol=0)
    np.testing.assert_allclose(gains.gp, gp, rtol=1e-9, atol=1e-9 * abs(gp[0]))
    assert gains.gp[0] == pytest.approx(-gains.gi, rel=1e-12)  # Gp(1) = -Gi


def test_a_step_of_the_zmp_reference_is_anticipated_tracked_and_the_com_settles_on_it():
    dt, zc = 0.005, 0.85
    model = CartTable(dt, zc)
    gains = preview_gains(model, PreviewParams())
    ref = np.zeros((2400, 2))
    ref[600:, 0] = 0.12  # x steps at 3 s, y at 4 s: asymmetric
    ref[800:, 1] = -0.07
    x = preview_trajectory(model, gains, np.zeros((2, 3)), ref)
    zmp = x[:, :, 0] - zc / G * x[:, :, 2]
    assert abs(x[599, 0, 0]) > 1e-3  # the CoM moves before the step: the preview acts
    assert np.all(x[:281] == 0.0) and np.any(x[282] != 0.0)  # from 1.6 s (320 samples) before it, not earlier
    np.testing.assert_allclose(x[-1, :, 0], [0.12, -0.07], atol=1e-7)  # the CoM settles on the reference
    np.testing.assert_allclose(x[-1, :, 1:], 0.0, atol=1e-7)
    err = np.abs(zmp - ref).max(axis=1)
    assert err[-1] < 1e-8 and err[-400:].max() < 1e-6  # the tracking error converges
    assert err[600:].max() < 0.5 * 0.12  # and stays below half the step


def _zmp_map(dt, zc, n, x0):
    """ZMP at samples 1..n as Z0 + M u and the DCM at sample n as xi0 + m_xi u (u: n jerks), by
    simulating the model in a loop (no prediction matrices)."""
    omega = math.sqrt(G / zc)

    def simulate(x, u):
        out = []
        for uk in u:
            c, v, a = x
            x = (c + v * dt + a * dt**2 / 2 + uk * dt**3 / 6, v + a * dt + uk * dt**2 / 2, a + uk * dt)
            out.append(x[0] - zc / G * x[2])
        return np.array(out + [x[0] + x[1] / omega])

    free = simulate(tuple(x0), np.zeros(n))
    m = np.stack([simulate((0.0, 0.0, 0.0), np.eye(n)[j]) for j in range(n)], axis=1)
    return free[:-1], m[:-1], free[-1], m[-1]


def test_the_lmpc_optimum_is_that_of_the_dense_qp_written_here_certified_by_its_kkt_conditions():
    dt, zc, n, f = 0.05, 0.9, 24, 70.0
    params = LmpcParams(horizon_time=n * dt, period=dt, zmp_weight=1.5, jerk_weight=2e-6, terminal_dcm_weight=f)
    x0 = np.array([[0.01, 0.25, 0.4], [-0.02, -0.35, 0.0]])  # pushed: the box will bind
    zref = np.zeros((n, 2))
    zref[10:, 0] = 0.2
    zref[:, 1] = -0.05
    lo, hi = np.array([-0.05, -0.1]), np.array([0.12, 0.03])  # a box, rows G p <= h
    normals = np.tile(np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]]), (n, 1, 1))
    offsets = np.tile(np.array([hi[0], -lo[0], hi[1], -lo[1]]), (n, 1))
    sol = LinearMpc(CartTable(dt, zc), params, 4).solve(x0, zref, normals, offsets)
    # the QP by hand: u = (u_x, u_y), cost 1.5/2 |Z - Zref|^2 + 1e-6 |u|^2 + 35 (xi_n - Zref_n)^2 per axis, box on Z
    blocks = [_zmp_map(dt, zc, n, x0[a]) for a in range(2)]
    h = scipy.linalg.block_diag(*[1.5 * m.T @ m + 2e-6 * np.eye(n) + f * np.outer(mx, mx) for _, m, _, mx in blocks])
    g = np.concatenate([1.5 * m.T @ (z0 - zref[:, a]) + f * mx * (x_free - zref[-1, a])
                        for a, (z0, m, x_free, mx) in enumerate(blocks)])
    rows, rhs = [], []
    for a, (z0, m, _, _) in enumerate(blocks):
        pad = [np.zeros_like(m)] * 2
        pad[a] = m
        rows += [np.hstack(pad), -np.hstack(pad)]
        rhs += [hi[a] - z0, z0 - lo[a]]
    big_a, b = np.vstack(rows), np.concatenate(rhs)
    u = np.concatenate([sol.jerk[:, 0], sol.jerk[:, 1]])
    slack = b - big_a @ u
    assert slack.min() > -1e-9  # feasible
    active = slack < 1e-7
    assert active.sum() >= 2  # the push makes the box bind
    aa = big_a[active]
    kkt = np.block([[h, aa.T], [aa, np.zeros((aa.shape[0],) * 2)]])
    solution = np.linalg.solve(kkt, np.concatenate([-g, b[active]]))
    u_eq, lam = solution[:2 * n], solution[2 * n:]
    assert lam.min() > -1e-9  # dual feasible: the equality-constrained optimum is the QP's optimum
    zmp_hand = np.concatenate([z0 + m @ u_eq[a * n:(a + 1) * n] for a, (z0, m, _, _) in enumerate(blocks)])
    np.testing.assert_allclose(np.concatenate([sol.zmp[:, 0], sol.zmp[:, 1]]), zmp_hand, atol=1e-8)
    np.testing.assert_allclose(u, u_eq, atol=1e-8 * max(1.0, np.abs(u_eq).max()))


def _piecewise_linear_refs(fs, dt, zc):
    """A piecewise-linear ZMP through knots chosen here (on grid points), and its References."""
    t_end = fs.duration
    n = int(math.floor(t_end / dt + 1e-9)) + 1
    t = dt * np.arange(n)
    left, right = fs.final_feet()
    centre = 0.5 * (left.sole_center(fs.sole) + right.sole_center(fs.sole))
    knots_t = np.array([0.0, 0.4, 0.9, 1.3, 1.8, t_end - 1.0, t[-1]])
    knots = np.array([[0.0, 0.0], [0.02, -0.09], [0.15, -0.1], [0.27, 0.12], [0.4, 0.0],
                      centre[:2], centre[:2]])
    zmp = np.zeros((n, 3))
    zmp[:, 0] = np.interp(t, knots_t, knots[:, 0])
    zmp[:, 1] = np.interp(t, knots_t, knots[:, 1])
    refs = References(t, zmp, zmp.copy(), np.tile([zc, 0.0, 0.0], (n, 1)), np.zeros((n, 2)), np.full(n, G / zc),
                      np.zeros(n, dtype=np.int8), np.zeros(n, dtype=np.int32))
    return refs, knots_t, knots


def _closed_form(t, knots_t, knots, omega):
    """xi(t) = v(t) + s/omega + e^{omega (t - T)} (xi_T - v_T - s/omega) segment by segment, backwards
    from rest at the end (Englsberger et al. 2015 for a linear VRP)."""
    xi = np.empty((t.size, 2))
    xi_end = knots[-1].copy()
    for i in range(len(knots_t) - 2, -1, -1):
        t0, t1 = knots_t[i], knots_t[i + 1]
        s = (knots[i + 1] - knots[i]) / (t1 - t0)
        inside = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
        v = knots[i + 1] + (t[inside, None] - t1) * s
        xi[inside] = v + s / omega + np.exp(omega * (t[inside, None] - t1)) * (xi_end - knots[i + 1] - s / omega)
        xi_end = knots[i] + s / omega + np.exp(omega * (t0 - t1)) * (xi_end - knots[i + 1] - s / omega)
    return xi


def test_the_constant_height_dcm_converges_to_the_closed_form_of_a_piecewise_linear_vrp_at_second_order():
    fs = walk_footsteps(2, 0.2, first_side=Side.LEFT, final_hold=1.0)
    zc = 0.92
    omega = math.sqrt(G / zc)
    errors = []
    for dt in (0.004, 0.002, 0.001):
        refs, knots_t, knots = _piecewise_linear_refs(fs, dt, zc)
        plan = plan_from_references(fs, refs, PlannerParams(dt=dt, com_height=zc, omega_mode="constant"))
        assert np.all(plan.omega == omega) and np.all(plan.omega_dot == 0.0)
        np.testing.assert_allclose(plan.vrp[:, 2], G / omega**2, rtol=1e-14)  # dz = g / omega^2 above the eCMP
        truth = _closed_form(refs.t, knots_t, knots, omega)
        errors.append(np.abs(plan.dcm[:, :2] - truth).max())
    assert errors[-1] < 2e-6  # [m]
    for coarse, fine in zip(errors, errors[1:]):
        assert 3.6 < coarse / fine < 4.4  # RK2: second order


COURSE = dict(n_steps=4, stride=0.22, step_width=0.2, heights=[0.05, 0.1, 0.1, 0.0], turn_radius=1.5,
              ds_duration=0.2, ss_duration=0.7, first_side=Side.RIGHT, final_hold=0.8)


@pytest.mark.parametrize("name", ["constant_dcm", "preview", "lmpc"])
def test_every_classic_plan_has_constant_omega_and_satisfies_the_lipm_identities(name):
    fs = walk_footsteps(**COURSE)  # heading changes, heights change
    params = PlannerParams(com_height=0.8)
    plan = make_planner(PlannerMethod(name)).plan(fs, params)
    omega = math.sqrt(G / 0.8)
    assert np.all(plan.omega == omega) and np.all(plan.omega_dot == 0.0)
    scale = np.abs(plan.dcm).max()
    np.testing.assert_allclose(plan.dcm_dot, omega * (plan.dcm - plan.vrp), atol=1e-12 * omega * scale)  # eq. 10
    np.testing.assert_allclose(plan.vrp - plan.ecmp, np.tile([0, 0, G / omega**2], (plan.n, 1)), atol=1e-12)
    np.testing.assert_allclose(plan.force, 90.0 * (plan.com_ddot + [0, 0, G]), rtol=1e-12, atol=1e-9)
    if name != "constant_dcm":  # the cart-table's own identities, exact at every sample
        np.testing.assert_allclose(plan.dcm, plan.com + plan.com_dot / omega, atol=1e-12 * scale)  # eq. 6
        np.testing.assert_allclose(plan.com_ddot[:, :2], omega**2 * (plan.com - plan.vrp)[:, :2], atol=1e-9)
    # the CoM integrates its velocity (trapezoid on the plan grid, O(dt^2))
    assert np.abs(np.diff(plan.com, axis=0) / plan.dt - 0.5 * (plan.com_dot[1:] + plan.com_dot[:-1])).max() < 1e-3
    # the planned horizontal VRP follows the references' eCMP and ends at rest over the final feet
    assert np.abs(plan.vrp[:, :2] - plan.extra.get("zmp_reference", plan.zmp)[:, :2]).max() < 0.15
    left, right = fs.final_feet()
    centre = 0.5 * (left.sole_center(fs.sole) + right.sole_center(fs.sole))
    assert np.linalg.norm(plan.com[-1, :2] - centre[:2]) < 0.02


def test_the_lmpc_plan_keeps_the_zmp_in_the_shrunk_support_polygon_at_every_qp_sample():
    fs = walk_footsteps(**COURSE)
    params = PlannerParams(com_height=0.8)
    lmpc = LmpcParams(margin=0.02)
    plan = make_planner(PlannerMethod("lmpc", lmpc=lmpc)).plan(fs, params)
    stride = samples_per_period(lmpc, params.dt)
    k = np.arange(0, plan.n, stride)
    normals, offsets = phase_rows(fs, plan.t[k], 0.02)
    excess = np.einsum("kmi,ki->km", normals, plan.zmp[k, :2]) - offsets
    assert excess.max() < 1e-8


def test_an_lmpc_period_that_is_not_a_multiple_of_dt_is_refused_naming_the_field():
    with pytest.raises(ConfigError) as err:
        samples_per_period(LmpcParams(period=0.0123), 0.005)
    assert err.value.field == "planner.lmpc.period"
    with pytest.raises(ConfigError) as err:
        PlannerMethod("zmp_preview")
    assert err.value.field == "planner.method" and "preview" in err.value.reason


def test_a_diverging_cart_table_plan_is_refused_instead_of_returned():
    from tvdcm_ocp.errors import InadmissiblePlanError

    fs = walk_footsteps(2, 0.2, final_hold=0.5)
    lmpc = LmpcParams(period=0.1, horizon_time=0.2, zmp_weight=1.0, jerk_weight=1e-9, terminal_dcm_weight=0.0,
                      margin=0.0)  # a 0.2 s horizon that cannot see the divergent mode
    with pytest.raises(InadmissiblePlanError) as err:
        make_planner(PlannerMethod("lmpc", lmpc=lmpc)).plan(fs, PlannerParams())
    assert err.value.field == "planner.method"


@pytest.mark.parametrize("name", ["preview", "lmpc", "constant_dcm"])
def test_a_classic_plan_from_a_measured_state_starts_from_it_on_every_axis(name):
    fs = walk_footsteps(**COURSE)
    params = PlannerParams(com_height=0.8)
    nominal = make_planner(PlannerMethod(name)).plan(fs, params)
    com0 = nominal.com[0] + [0.01, -0.02, 0.005]
    dcm0 = nominal.dcm[0] + [0.03, 0.04, -0.01]  # a push: the DCM off the plan, asymmetric
    dcm_dot0 = np.array([0.1, 0.15, -0.02])
    plan = make_planner(PlannerMethod(name)).plan(fs, params, com0=com0, dcm0=dcm0, dcm_dot0=dcm_dot0)
    np.testing.assert_allclose(plan.com[0], com0, atol=1e-12)
    np.testing.assert_allclose(plan.dcm[0], dcm0, atol=1e-9)
    np.testing.assert_allclose(plan.dcm_dot[0], dcm_dot0, atol=1e-9)
