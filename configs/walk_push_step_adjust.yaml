# Pushes in single support while walking on flat ground, with step adjustment: the unconstrained
# MPC re-solved every tick, and the next two footholds and the swing time moved by the step QP
# whenever the stance foot cannot absorb the predicted DCM offset at touch-down. A base velocity
# change of 0.2-0.6 m/s, forward, backward, inward (toward the swing leg) and outward, at 25/50/75 %
# of footstep 1's single support: 4 x 5 x 3 = 60 walks. The same walks without adjustment are
# the unconstrained half of results/walk_push_sweep/. What adjustment costs per tick is measured by
# scripts/bench_step_adjustment.py. Regenerates results/walk_push_step_adjust/ with:
#   tvdcm run configs/walk_push_step_adjust.yaml   (~15 min on 2 cores)
name: walk_push_step_adjust
kind: sweep
description: "pushes in swing with step adjustment (flat, 4 steps of 0.25 m)"
base:
  kind: walk
  footsteps:
    generator: {type: walk, n_steps: 4, stride: 0.25, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
    final_ds_duration: 0.32
    final_hold: 0.5
  terrain: {friction: 0.8}
  planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}}
  mpc: {horizon: 100, variant: unconstrained}
  walking: {replan: every_tick, step_adjustment: {enabled: true}}
  dcm: {k_xi: 2.0, k_Xi: 0.3}
  sim: {cone: elliptic, impratio: 10.0}
  video: {enabled: false}
  pushes: [{at: {step: 1, phase: single, fraction: 0.5}, direction: forward, speed: 0.1}]
sweep:
  grid:
    pushes[0].direction: [forward, backward, inward, outward]
    pushes[0].speed: [0.2, 0.3, 0.4, 0.5, 0.6]
    pushes[0].at.fraction: [0.25, 0.5, 0.75]
summary:
  columns: [completed, fell, fall_time, footholds_reached, dcm_error_m.horizontal_max, cop_outside_polygon_m.max,
            step_adjustment.adjustments, step_adjustment.refusals, step_adjustment.refusal_reasons,
            step_adjustment.max_capture_residual_m, step_adjustment.steps_changed, qp_failures, fallbacks]
  plots:
    - {type: map, x: "pushes[0].speed", y: "pushes[0].at.fraction", facet: "pushes[0].direction", value: completed,
       title: "with step adjustment: walk completed after a push in single support",
       xlabel: "push [m/s]", ylabel: "share of the single support"}
    - {type: rate, group: "pushes[0].direction", value: completed, title: "walks completed, per push direction"}
