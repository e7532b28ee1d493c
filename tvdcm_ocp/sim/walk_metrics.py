"""Numbers of a closed-loop walk, from the per-tick log and the walking controller's records."""

from __future__ import annotations

import mujoco
import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.planning.support_polygon import distance_outside_hulls
from tvdcm_ocp.sim.walking import WalkResult, WalkSetup


def _rms_max(err: np.ndarray) -> dict:
    """Per-axis and horizontal RMS and max of errors (K, 3) [m]."""
    if len(err) == 0:
        return {}
    horiz = np.linalg.norm(err[:, :2], axis=1)
    return {"rms": np.sqrt(np.mean(err**2, axis=0)), "max": np.abs(err).max(axis=0),
            "horizontal_rms": float(np.sqrt(np.mean(horiz**2))), "horizontal_max": float(horiz.max())}


def _pct(values, q) -> float:
    return float(np.percentile(values, q)) if len(values) else float("nan")


def measured_vrp(log: dict, mass: float) -> np.ndarray:
    """VRP from the MuJoCo sole forces: r = x - (sum f - m g e_z) / (m (omega^2 - omega_dot)) (eq. 9) (K, 3)."""
    lam = log["ref_omega"] ** 2 - log["ref_omega_dot"]
    accel = log["force_meas"].sum(axis=1) / mass - np.array([0.0, 0.0, GRAVITY])
    return log["com"] - accel / lam[:, None]


def sole_corners(centers: np.ndarray, yaws: np.ndarray, half_length: float, half_width: float) -> np.ndarray:
    """Corners (..., 4, 2) [m] of rectangular soles centred at ``centers`` (..., 2) [m] with ``yaws`` (...) [rad]."""
    c, s = np.cos(yaws)[..., None], np.sin(yaws)[..., None]
    lx = np.array([1.0, 1.0, -1.0, -1.0]) * half_length
    ly = np.array([-1.0, 1.0, 1.0, -1.0]) * half_width
    return np.stack([centers[..., :1] + c * lx - s * ly, centers[..., 1:2] + s * lx + c * ly], axis=-1)


def cop_outside(log: dict, half_length: float, half_width: float, weight: float,
                loaded: float = 0.02, ahead: float = 0.0) -> np.ndarray:
    """(K,) distance [m] of the measured CoP (MuJoCo contact forces) outside the support polygon of
    the soles that carry at least ``loaded`` body weights, from the logged sole poses; the sole's
    centre lies ``ahead`` [m] of the sole frame along the foot; 0 inside, NaN for a tick without a
    loaded sole. Closed form over all ticks at once (the convex hull of the
    loaded soles' corners, :func:`distance_outside_hulls`)."""
    fz, cop = log["force_meas"][:, :, 2], log["cop_meas"]
    yaw = log["foot_yaw"]
    centers = log["foot_pos"][:, :, :2] + ahead * np.stack([np.cos(yaw), np.sin(yaw)], axis=-1)
    corners = sole_corners(centers, yaw, half_length, half_width)  # (K, 2, 4, 2)
    on = fz >= loaded * weight
    # a tick with one loaded sole: that sole's corners twice (the hull is the sole)
    left = np.where(on[:, 0, None, None], corners[:, 0], corners[:, 1])
    right = np.where(on[:, 1, None, None], corners[:, 1], corners[:, 0])
    valid = on.any(axis=1) & np.isfinite(cop).all(axis=1) & np.isfinite(corners).all(axis=(1, 2, 3))
    out = np.full(len(fz), np.nan)
    hulls = np.concatenate([left, right], axis=1)[valid]  # (K', 8, 2)
    out[valid] = distance_outside_hulls(cop[valid], hulls)
    return out


def _outside_stats(values) -> dict | None:
    """max and p99 of a per-tick distance outside the support [m], ticks over 5 mm; None if not logged."""
    if values is None:
        return None
    v = np.asarray(values)[np.isfinite(values)]
    if v.size == 0:
        return None
    return {"max": float(v.max()), "p99": _pct(v, 99), "ticks_over_5mm": int(np.sum(v > 0.005))}


def _constrained_stats(ctrl) -> dict | None:
    """How often the ZMP-constrained MPC had to act, whether it could keep the DCM on the plan, and
    what it cost; None for the unconstrained variant."""
    if ctrl.params.variant != "zmp_polygon":
        return None
    solves = ctrl.constrained
    gaps = np.array([c.dcm_gap_end for c in solves if not c.fallback])
    wall = np.array([c.wall_time for c in solves]) * 1e3
    flagged = [c.time for c in solves if not c.fallback and c.dcm_gap_end > ctrl.params.zmp.step_change_gap]
    return {"windows_checked": ctrl.constraint_checks, "active_solves": len(solves),
            "qp_failures": sum(c.fallback for c in solves),
            "step_change_needed": len(flagged), "step_change_first_time": flagged[0] if flagged else None,
            "dcm_gap_end_max_m": float(gaps.max()) if gaps.size else 0.0,
            "solve_ms": {"median": _pct(wall, 50), "p90": _pct(wall, 90)} if wall.size else None}


def _height_stats(ctrl) -> dict | None:
    """How often the omega/height NLP re-planned the preview, how much it moved the height, what it
    cost; None for the other variants."""
    if ctrl.params.variant != "omega_bounds":
        return None
    h = ctrl.height_replans
    ms = np.array([r.solve_time for r in h]) * 1e3
    return {"replans": len(ctrl.replans), "nlp_replans": len(h),
            "active_samples": {k: int(sum(r.active[k] for r in h)) for k in ("rho", "beta", "dz_min", "dz_max")},
            "max_height_change_m": max((r.max_height_change for r in h), default=0.0),
            "nlp_ms": {"median": _pct(ms, 50), "max": float(ms.max())} if ms.size else None}


def _adjustment_stats(ctrl) -> dict | None:
    """Where and how far the step adjustment moved the footholds and the step times, what it cost;
    None when it is off."""
    if ctrl.adjuster is None:
        return None
    done = [a for a in ctrl.adjustments if a.status == "adjusted"]
    refused = [a for a in ctrl.adjustments if a.status.startswith("refused")]
    ms = np.array([a.solve_time for a in done]) * 1e3
    moved = []
    for j, (a, b) in enumerate(zip(ctrl.nominal.steps, ctrl.footsteps.steps)):
        d = float(np.hypot(b.pose.x - a.pose.x, b.pose.y - a.pose.y))
        if d > 1e-9 or abs(b.ss_duration - a.ss_duration) > 1e-9:
            moved.append({"step": j, "moved_m": d, "ss_duration": b.ss_duration, "nominal_ss_duration": a.ss_duration})
    log = np.array(ctrl.capture_log) if ctrl.capture_log else np.zeros((0, 4))
    over = np.flatnonzero(log[:, 2] > ctrl.params.step_adjustment.trigger)
    first = int(over[0]) if over.size else None
    return {"adjustments": len(done), "refusals": len(refused), "refused_ticks": ctrl.refused_ticks,
            "first_time": done[0].time if done else None,
            "refusal_reasons": sorted({a.status for a in refused}),
            "steps_changed": moved, "surfaces": sorted({a.surface for a in done}),
            "max_capture_residual_m": max((a.residual for a in done), default=0.0),
            "max_predicted_offset_m": float(log[:, 2].max()) if log.size else 0.0,
            # at the first trigger: the offset by the time-varying DCM and by the constant-omega capture point
            "trigger_offset_m": None if first is None else {"time_varying": float(log[first, 2]),
                                                            "constant_omega": float(log[first, 3])},
            "tick_ms": {"median": _pct(ms, 50), "p90": _pct(ms, 90), "max": float(ms.max())} if ms.size else None}


def stance_slip(log: dict, weight: float, settle: float = 0.05, loaded: float = 0.1) -> list[dict]:
    """Per stance interval of each foot: largest horizontal drift of the sole while it carries at
    least ``loaded`` body weights (MuJoCo force), from where it was ``settle`` [s] after the interval
    began. A foot that is being unloaded for lift-off and peels off is not slipping [m]."""
    out = []
    t, stance, feet = log["t"], log["ref_stance"] > 0.5, log["foot_pos"]
    fz = log["force_meas"][:, :, 2]
    for i, side in enumerate(("left", "right")):
        s = stance[:, i]
        edges = np.flatnonzero(np.diff(np.concatenate([[0], s.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            k0 = int(np.searchsorted(t, t[a] + settle))
            keep = np.flatnonzero(fz[k0:b, i] >= loaded * weight) + k0
            if keep.size == 0:
                continue
            drift = np.linalg.norm(feet[keep, i, :2] - feet[keep[0], i, :2], axis=1)
            out.append({"foot": side, "t0": float(t[a]), "t1": float(t[b - 1]), "slip": float(drift.max())})
    return out


# the control tick's parts as the loop logs them (sim/loop.py): state read and sensing, Pinocchio,
# contacts + walking reference + DCM law, whole-body QP build and solve
TICK_PARTS = (("state", "time_state"), ("pinocchio", "time_terms"), ("reference", "time_reference"),
              ("qp_build", "time_build"), ("qp_solve", "time_qp"))


def loop_time_split(loop, frames: float = 0.0) -> dict:
    """Where the closed loop's wall time went [s]: the control ticks by part (``control_other``:
    the rest of the tick, e.g. the torque map), MuJoCo's steps (``physics``), the video recorder's
    per-tick frames (``frames``, measured by the caller) and the rest (``loop_other``: logging,
    fall checks, pushes, the progress bar)."""
    L = loop.log
    tick = float(np.sum(L["time_tick"])) if len(L["t"]) else 0.0
    parts = {f"control_{name}": float(np.sum(L[key])) if len(L["t"]) else 0.0 for name, key in TICK_PARTS}
    parts["control_other"] = tick - sum(parts.values())
    return {**parts, "physics": float(loop.physics_time), "frames": float(frames),
            "loop_other": float(loop.wall_time) - tick - float(loop.physics_time) - float(frames)}


def _estimation(setup: WalkSetup, result: WalkResult) -> dict:
    """The stand calibration (its settings, the estimate; None if the robot did not stand), the vertical
    force observer at the walk's end, and, as the simulation knows it, the true mass [kg] (MuJoCo's)."""
    out = {"true_mass_kg": float(mujoco.mj_getTotalmass(result.model))}
    if setup.estimation.enabled:
        out.update({"stand_time": setup.estimation.duration, "window": setup.estimation.window})
        out.update(result.calibration.as_dict() if result.calibration is not None else {"mass_kg": None})
    if result.observer is not None:  # at the walk's end: r_z [N] and the mass it gives
        out.update({"observer_gain": result.observer.gain, "observer_force_n": result.observer.residual,
                    "observer_mass_kg": result.observer.measured_mass})
    return out


def walk_metrics(setup: WalkSetup, result: WalkResult) -> dict:
    loop, ctrl = result.loop, result.controller
    L = loop.log
    mass = result.robot.mass
    weight = mass * GRAVITY
    landings = [{"step": d.step, "time": d.time, "timing": d.timing, "error": d.error,
                 "error_z": d.landed.z - d.target.z, "target": [d.target.x, d.target.y, d.target.z],
                 "landed": [d.landed.x, d.landed.y, d.landed.z]} for d in ctrl.landings]
    n_steps = len(setup.footsteps.steps)
    reached = [d for d in landings if d["error"] <= 0.02 and d["timing"] != "forced"]
    slips = stance_slip(L, weight)
    fz = L["force_meas"][:, :, 2]
    replan_ms = np.array([r.wall_time for r in ctrl.replans]) * 1e3
    offsets = [float(np.linalg.norm((r.dcm_measured - r.dcm_planned)[:2])) for r in ctrl.replans]
    mpc_ms = np.array(ctrl.mpc_wall_time) * 1e3
    tick = {k: float(np.median(L[k]) * 1e3) for k in ("time_terms", "time_build", "time_qp", "time_tick")}
    tick["time_tick_p90"] = _pct(L["time_tick"] * 1e3, 90)
    tick["replan_per_tick"] = float(replan_ms.sum() / max(1, len(L["t"])))
    final = ctrl.footsteps.final_feet()  # the footholds as adjusted, if they were
    end = L["foot_pos"][-1] if len(L["t"]) else np.full((2, 3), np.nan)
    final_err = [float(np.linalg.norm(end[i] - final[i].position)) for i in range(2)]
    completed = not loop.fell and len(reached) == n_steps
    sole = result.robot.sole
    outside = cop_outside(L, 0.5 * (sole.heel + sole.toe), 0.5 * sole.width, weight,
                          ahead=0.5 * (sole.toe - sole.heel))
    outside = outside[np.isfinite(outside)]
    out = {
        "completed": completed,
        "steps_planned": n_steps, "steps_completed": len(landings), "footholds_reached": len(reached),
        "fell": loop.fell, "fall_time": loop.fall_time, "fall_reason": loop.fall_reason,
        "simulated_time": loop.sim_time,
        "final_foot_error_m": final_err,
        "replan": setup.walking.replan, "omega_mode": setup.walking.planner.omega_mode,
        "variant": setup.walking.variant,
        "sensing": {"q_std": setup.sensing.q_std, "v_std": setup.sensing.v_std, "filter": setup.sensing.filter},
        "model_error": {"mass_scale": setup.model_error.mass_scale, "com_offset": list(setup.model_error.com_offset),
                        "friction": setup.model_error.friction},
        "dcm_error_m": _rms_max(L["ref_dcm_plan"] - L["dcm"]),
        "dcm_error_vs_tracked_reference_m": _rms_max(L["dcm_ref"] - L["dcm"]),
        "dcm_error_vs_reverse_time_plan_m": _rms_max(L["ref_dcm_rk2"] - L["dcm"]),
        "vrp_command_error_m": _rms_max(L["vrp_cmd"] - L["ref_vrp"]),
        "vrp_measured_error_m": _rms_max(measured_vrp(L, mass) - L["ref_vrp"]),
        "landing_error_m": {"max": max((d["error"] for d in landings), default=float("nan")),
                            "per_step": [d["error"] for d in landings]},
        "landings": landings,
        "touchdown_timing": {k: sum(d["timing"] == k for d in landings) for k in ("early", "on_time", "late", "forced")},
        "stance_slip_m": {"max": max((s["slip"] for s in slips), default=float("nan")),
                          "per_stance": [s["slip"] for s in slips]},
        "cop_outside_polygon_m": {"max": float(outside.max()) if outside.size else float("nan"),
                                  "p99": _pct(outside, 99),
                                  "ticks_over_5mm": int(np.sum(outside > 0.005))},
        "mpc_zmp_outside_polygon_m": _outside_stats(L.get("ref_mpc_zmp_outside")),
        "constrained_mpc": _constrained_stats(ctrl),
        "omega_bounds": _height_stats(ctrl),
        "step_adjustment": _adjustment_stats(ctrl),
        "peak_vertical_force_mg": {"total": float(fz.sum(axis=1).max() / weight) if len(fz) else float("nan"),
                                   "per_foot": float(fz.max() / weight) if len(fz) else float("nan")},
        "qp_failures": int(np.sum(L["qp_success"] == 0)), "fallbacks": loop.n_fallbacks,
        "fallback_statuses": loop.fallback_statuses,
        "replan_dcm_offset_m": {"median": _pct(offsets, 50), "max": max(offsets, default=float("nan"))},
        "planner_ms": {"replans": len(replan_ms), "median": _pct(replan_ms, 50), "p90": _pct(replan_ms, 90),
                       "max": float(replan_ms.max()) if len(replan_ms) else float("nan")},
        "mpc_every_tick_ms": {"median": _pct(mpc_ms, 50), "p90": _pct(mpc_ms, 90)} if len(mpc_ms) else None,
        "tick_ms_median": tick,
        "real_time_factor": loop.sim_time / loop.wall_time if loop.wall_time > 0 else float("nan"),
        "physics_ms_per_step": loop.physics_time / max(1, round(loop.sim_time / setup.sim.timestep)) * 1e3,
    }
    if setup.estimation.enabled or setup.observer.enabled:  # what the stand and the observer measured
        out["estimation"] = _estimation(setup, result)
    return out
