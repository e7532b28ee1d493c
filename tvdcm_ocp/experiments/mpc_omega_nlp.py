"""Experiment kind ``mpc_omega_nlp``: CoM height and omega planned together under omega > rho and
omega^2 - omega_dot > beta, on a footstep plan whose nominal quintic height breaks them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tvdcm_ocp.compiled.omega_nlp import solve_omega_nlp  # nlp.solver: ipopt | compiled
from tvdcm_ocp.errors import ConfigError, InadmissiblePlanError
from tvdcm_ocp.experiments.io import save_figure
from tvdcm_ocp.experiments.report import write_report
from tvdcm_ocp.experiments.planning import read_planning
from tvdcm_ocp.experiments.registry import RunOptions
from tvdcm_ocp.experiments.schema import Section
from tvdcm_ocp.planning.omega_nlp import (
    OmegaBounds,
    SOLVERS,
    OmegaNlpParams,
    height_reference,
    plan_with_height,
    reverse_time_omega,
)
from tvdcm_ocp.planning.planner import plan_walk

MAX_NLP_SAMPLES = 20_000  # 100 s at dt = 5 ms: four decision variables per sample for IPOPT
MAX_ITERATIONS = 10_000


def omega_bounds_from_config(sec: Section) -> OmegaBounds:
    """``bounds:`` rho [1/s], beta [1/s^2], dz_min, dz_max [m]."""
    d = OmegaBounds()
    values = [sec.number(k, getattr(d, k)) for k in ("rho", "beta", "dz_min", "dz_max")]
    try:
        b = OmegaBounds(*values)
    except ConfigError as exc:
        raise ConfigError(f"{sec.path}.{exc.field}", exc.reason) from None
    sec.done()
    return b


def omega_nlp_from_config(sec: Section) -> OmegaNlpParams:
    """``nlp:`` acceleration_weight, jerk_weight, tolerance, max_iter, active_margin."""
    d = OmegaNlpParams()
    max_iter = sec.integer("max_iter", d.max_iter, minimum=1)
    if max_iter > MAX_ITERATIONS:
        raise ConfigError(sec._field("max_iter"), f"must be at most {MAX_ITERATIONS}, got {max_iter}")
    p = OmegaNlpParams(sec.number("acceleration_weight", d.acceleration_weight, nonnegative=True),
                       sec.number("jerk_weight", d.jerk_weight, nonnegative=True),
                       sec.number("tolerance", d.tolerance, minimum=1e-14, maximum=1.0), max_iter,
                       sec.number("active_margin", d.active_margin, positive=True),
                       sec.string("solver", d.solver, choices=SOLVERS))
    sec.done()
    return p


def _check_bounds(ref, bounds: OmegaBounds, path: str = "bounds") -> None:
    """The NLP keeps the nominal height (and so alpha^2 and omega_f = alpha_f) at both ends: bounds
    those ends break make it infeasible before IPOPT is asked."""
    gap = ref.z - ref.z_ecmp
    alpha2 = ref.alpha2
    ends = [0, ref.z.size - 1]
    low_beta = float(min(alpha2[i] for i in ends))
    if bounds.beta >= low_beta:
        raise ConfigError(f"{path}.beta", f"{bounds.beta:g} 1/s^2 is not below alpha^2 = {low_beta:.3g} 1/s^2 of "
                                          "the standing start or end, which the NLP keeps; the problem is infeasible")
    omega_f = float(np.sqrt(alpha2[-1]))
    if bounds.rho >= omega_f:
        raise ConfigError(f"{path}.rho", f"{bounds.rho:g} 1/s is not below the final omega = alpha_f = "
                                         f"{omega_f:.3g} 1/s, which the NLP keeps; the problem is infeasible")
    for i in ends:
        if gap[i] < bounds.dz_min:
            raise ConfigError(f"{path}.dz_min", f"{bounds.dz_min:g} m is above the CoM height {gap[i]:.3g} m over the "
                                                "eCMP at the start or end, which the NLP keeps; infeasible")
        if gap[i] > bounds.dz_max:
            raise ConfigError(f"{path}.dz_max", f"{bounds.dz_max:g} m is below the CoM height {gap[i]:.3g} m over the "
                                                "eCMP at the start or end, which the NLP keeps; infeasible")


def _figure(t, ref, result, bounds, nominal_omega):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b, c) = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    a.plot(t, ref.z, "--", label="nominal quintic CoM height")
    a.plot(t, result.z, label="constrained CoM height")
    a.plot(t, ref.z_ecmp, ":", label="eCMP height")
    a.set_ylabel("height [m]")
    a.set_title(r"Step down repaired by the $\omega$ NLP: CoM height, $\omega^2-\dot\omega$ and $\omega$ "
                "within their bounds", fontsize=10)
    a.legend(fontsize=9)
    b.plot(t, ref.alpha2, "--", label=r"nominal $\alpha^2$")
    b.plot(t, result.alpha2, label=r"constrained $\omega^2-\dot\omega=\alpha^2$")
    b.axhline(bounds.beta, color="r", lw=0.8, label=r"$\beta$")
    b.set_ylabel(r"$\omega^2-\dot\omega$ [1/s$^2$]")
    b.legend(fontsize=9)
    if nominal_omega is not None:
        c.plot(t, nominal_omega, "--", label=r"nominal $\omega$ (reverse RK2)")
    c.plot(t, result.omega, label=r"constrained $\omega$")
    c.axhline(bounds.rho, color="r", lw=0.8, label=r"$\rho$")
    c.set_ylabel(r"DCM frequency $\omega$ [1/s]")
    c.set_xlabel("time [s]")
    c.legend(fontsize=9)
    return fig


def parse(config: Section):
    """Footsteps, planner parameters, bounds and NLP settings; everything validated."""
    footsteps, params = read_planning(config)
    bounds = omega_bounds_from_config(config.section("bounds"))
    nlp = omega_nlp_from_config(config.section("nlp"))
    config.done()
    return footsteps, params, bounds, nlp


def run(config: Section, out_dir: Path, options: RunOptions) -> dict:
    footsteps, params, bounds, nlp = parse(config)

    ref = height_reference(footsteps, params.dt, params.com_height, params.mass, params.zmp, params.com_height_descent)
    if ref.z.size > MAX_NLP_SAMPLES:
        raise ConfigError("planner.dt", f"the NLP would have {ref.z.size} samples; at most {MAX_NLP_SAMPLES} "
                                        "(a shorter plan or a larger dt)")
    _check_bounds(ref, bounds)
    t = params.dt * np.arange(ref.z.size)
    nominal = {"alpha2_min": float(ref.alpha2.min()), "zdd_min": float(ref.zdd.min())}
    nominal_omega = None
    try:
        plan_walk(footsteps, params)
        nominal["planner"] = "admissible"
        nominal_omega = reverse_time_omega(ref.alpha2, params.dt)
        nominal["omega_min"] = float(nominal_omega.min())
    except InadmissiblePlanError as exc:
        nominal["planner"] = f"inadmissible: {exc}"
    nominal["breaks_beta"] = bool(ref.alpha2.min() < bounds.beta)
    nominal["breaks_rho"] = bool(nominal_omega is None or nominal_omega.min() < bounds.rho)

    result = solve_omega_nlp(ref, bounds, nlp)
    plan = plan_with_height(footsteps, result, params)
    plan.save(out_dir / "plan.npz")
    save_figure(_figure(t, ref, result, bounds, nominal_omega), out_dir / "omega_nlp.png")
    metrics = {
        "bounds": bounds.__dict__,
        "nominal": nominal,
        "constrained": {
            "solver": nlp.solver, "status": result.status, "iterations": result.iterations,
            "cost": result.cost, "max_height_change_m": result.max_height_change,
            "omega_min": float(result.omega.min()), "alpha2_min": float(result.alpha2.min()),
            "active_samples": result.active, "active_times_s": result.active_times,
            "plan_omega_matches_nlp": float(np.abs(plan.omega - result.omega).max()),
            "normal_force_min_N": float(plan.force[:, 2].min()),
        },
    }
    write_report(out_dir, metrics, {"solve_time_s": result.solve_time})  # wall time apart, not committed
    if not options.quiet:
        print(f"  nominal: {nominal['planner']}; constrained: {result.status}, height change "
              f"{1e3 * result.max_height_change:.1f} mm, active {result.active}")
    return {"max_height_change_m": result.max_height_change, "status": result.status}
