"""The late descent: how a swing foot that has not touched down at its planned time keeps going down.

The sole lags its command by the swing task's tracking error: at the planned touch-down of a
0.10-0.30 m step down Talos's sole is still 10-15 mm above the planned surface (2-5 mm *below* it
on flat ground and step-ups, which touch down early). A constant late speed must then choose
between a soft contact and a short wait on one foot: 0.15 m/s reached 2.5-2.8 m g of peak vertical
force on stepping stones and 0.10/0.20 m blocks, 0.08 m/s made the 0.30 m step down wait so long on
one foot that Talos tipped over.

``approach`` (the default) makes the speed depend on the height ``h`` that remains, the measured
sole above the planned surface (the footstep plan knows the surface under the foot: the target's z),

    v(h) = v_td + h / T_a      (capped at max_speed),    ramped in by min_jerk(tau / late_ramp)

from the rest at which the nominal swing ends. A foot that follows it closes the remaining height
at first order with time constant T_a and meets the surface at v_td (``touchdown_speed``), however
far it lagged: h(tau) = (h0 + c) exp(-tau / T_a) - c with c = v_td T_a (after the ramp), contact
after T_a ln(1 + h0 / c). The position command stays *on* the planned surface, sinking under it at
``sink_speed`` only: what hits the ground is then the commanded v_td, not the PD's pull towards a
command that ran ahead below the surface (a command 6 mm under it at contact hit the ground at
0.14 m/s with 0.08 m/s commanded: the swing task's kp / kd = 10 1/s turns that lead into speed). The slow sink
keeps a foot that the body holds off (a leg at full stretch on a 0.30 m step down) pressing on.
Below the planned surface without contact (the ground is lower than planned) the foot goes on at
v_td, its position led by the depth it has reached; it never goes below ``max_late_depth`` under
the target (there it holds). Without a measurement the foot is taken to be on its command (h = 0):
a steady descent at v_td.

With the defaults (0.10 m/s, T_a = 0.1 s, the swing task's own kd / kp, and 0.02 m/s) the peak
vertical force of Talos's walks is 1.72 m g on configs/walk_stepping_stones.yaml, 1.70 on
walk_blocks_tall.yaml and 1.62 on walk_step_down.yaml (constant 0.15 m/s: 2.82, 2.48, 2.18), and
walk_step_down_030.yaml walks (2.06 m g, at an early touch-down of a nominal swing on flat ground; constant
0.08 m/s: a forced touch-down and a fall). T_a = 0.05 s came in faster (2.47 m g on walk_push_recovery.yaml,
against 2.37), T_a = 1 s too slowly for the 0.30 m step down (forced, fell).

``constant`` is the former law: ``late_descent_speed`` whatever the height left.
"""

from __future__ import annotations

from tvdcm_ocp.references.polynomials import min_jerk, min_jerk_integral


def constant_descent(tau: float, z_target: float, p, foot_z: float | None = None) -> tuple[float, float, float]:
    """(z, z_dot, z_ddot) ``tau`` [s] after the planned end of a swing (params ``p``, target height
    ``z_target`` [m]): ``p.late_descent_speed`` ramped in over ``p.late_ramp``, down to
    ``p.max_late_depth`` below the target; the measured ``foot_z`` is not used."""
    return _steady(tau, z_target, p.late_descent_speed, p)


def approach_descent(tau: float, z_target: float, p, foot_z: float | None = None) -> tuple[float, float, float]:
    """(z, z_dot, z_ddot) ``tau`` [s] after the planned end of a swing, by the approach law of the
    module docstring, from the measured sole height ``foot_z`` [m] (None: on its command)."""
    if foot_z is None:
        return _steady(tau, z_target, p.touchdown_speed, p)
    floor = z_target - p.max_late_depth
    if foot_z <= floor:
        return floor, 0.0, 0.0
    h = foot_z - z_target
    sink = p.sink_speed * p.late_ramp * min_jerk_integral(tau / p.late_ramp)
    w, dw, _ = min_jerk(tau / p.late_ramp)
    if h <= 0.0:  # at or below the planned surface without contact: on at v_td, led by the depth reached
        return max(foot_z + h - sink, floor), -w * p.touchdown_speed, -dw / p.late_ramp * p.touchdown_speed
    speed = p.touchdown_speed + h / p.approach_time
    closing = speed < p.max_speed  # d speed / dh = 1 / T_a unless capped
    speed = min(speed, p.max_speed)
    rate = -w * speed  # z_dot; along it h_dot = rate, so speed_dot = rate / T_a while closing
    return max(z_target - sink, floor), rate, -dw / p.late_ramp * speed - (w * rate / p.approach_time if closing else 0.0)


def _steady(tau: float, z_target: float, v: float, p) -> tuple[float, float, float]:
    """Descent at speed v [m/s], ramped in by min-jerk over ``p.late_ramp``, to ``p.max_late_depth``."""
    ramp = p.late_ramp
    depth = v * ramp * min_jerk_integral(tau / ramp)
    if depth >= p.max_late_depth:
        return z_target - p.max_late_depth, 0.0, 0.0
    w, dw, _ = min_jerk(tau / ramp)
    return z_target - depth, -v * w, -v * dw / ramp


LATE_DESCENTS = {"approach": approach_descent, "constant": constant_descent}
