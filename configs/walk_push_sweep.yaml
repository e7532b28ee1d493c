# Pushes while walking on flat ground: unconstrained vs ZMP-constrained MPC, re-solved from the
# measured DCM every control tick. A base velocity change of 0.2, 0.4 or 0.6 m/s, forward, backward, inward
# (toward the swing leg) and outward, in the double support before footstep 1 or at 25/50/75 % of
# its single support: 2 x 4 x 4 x 3 = 96 walks. Regenerates results/walk_push_sweep/ with:
#   tvdcm run configs/walk_push_sweep.yaml
name: walk_push_sweep
kind: sweep
description: "pushes while walking (flat, 4 steps of 0.25 m)"
base:
  kind: walk
  footsteps:
    generator: {type: walk, n_steps: 4, stride: 0.25, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
    final_ds_duration: 0.32
    final_hold: 0.5
  terrain: {friction: 0.8}
  planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}}
  mpc: {horizon: 100, variant: unconstrained}
  walking: {replan: every_tick}
  dcm: {k_xi: 2.0, k_Xi: 0.3}
  sim: {cone: elliptic, impratio: 10.0}
  video: {enabled: false}
  pushes: [{at: {step: 1, phase: single, fraction: 0.5}, direction: forward, speed: 0.1}]
sweep:
  grid:
    mpc.variant: [unconstrained, zmp_polygon]
    pushes[0].direction: [forward, backward, inward, outward]
    pushes[0].speed: [0.2, 0.4, 0.6]
  zip:
    pushes[0].at.phase: [double, single, single, single]
    pushes[0].at.fraction: [0.5, 0.25, 0.5, 0.75]
summary:
  columns: [completed, fell, fall_time, footholds_reached, dcm_error_m.horizontal_max,
            mpc_zmp_outside_polygon_m.max, cop_outside_polygon_m.max, constrained_mpc.active_solves,
            constrained_mpc.step_change_needed, constrained_mpc.dcm_gap_end_max_m, constrained_mpc.solve_ms.median,
            qp_failures, fallbacks]
  plots:
    - {type: map, x: "pushes[0].speed", y: ["pushes[0].at.phase", "pushes[0].at.fraction"], facet: "pushes[0].direction",
       value: completed, where: {mpc.variant: unconstrained}, title: "unconstrained MPC: walk completed after the push",
       xlabel: "push [m/s]", ylabel: "when (support, fraction)"}
    - {type: map, x: "pushes[0].speed", y: ["pushes[0].at.phase", "pushes[0].at.fraction"], facet: "pushes[0].direction",
       value: completed, where: {mpc.variant: zmp_polygon}, title: "ZMP-constrained MPC: walk completed after the push",
       xlabel: "push [m/s]", ylabel: "when (support, fraction)"}
    - {type: line, x: "pushes[0].speed", y: mpc_zmp_outside_polygon_m.max, hue: mpc.variant,
       where: {"pushes[0].direction": forward, "pushes[0].at.fraction": 0.5, "pushes[0].at.phase": single},
       title: "forward push mid-swing: the MPC's ZMP outside the support", xlabel: "push [m/s]",
       ylabel: "largest distance outside the polygon [m]"}
    - {type: rate, group: mpc.variant, value: completed, title: "walks completed, every push"}
