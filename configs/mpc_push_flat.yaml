# Unconstrained vs ZMP-constrained MPC under an initial DCM push, flat walk (4 steps of 0.25 m).
# Window N = 100 (0.5 s) at the start of the plan; push 0 .. 0.125 m forward and lateral: 12 cases.
# Regenerates results/mpc_push_flat/ with: tvdcm run configs/mpc_push_flat.yaml
name: mpc_push_flat
kind: sweep
description: "push sweep, flat walk (N = 100, margin 1 cm)"
base:
  kind: mpc_push
  footsteps:
    generator: {type: flat, n_steps: 4, stride: 0.25}
    final_hold: 0.5
  planner: {dt: 0.005, com_height: 0.85, mass: 90.0}
  mpc: {horizon: 100, solver: riccati}
  constrained:
    backend: daqp
    margin: 0.01
    timing_backends: [daqp, qpoases, osqp, proxqp, hpipm]
  push: {offset: 0.0, direction: forward}
sweep:
  grid:
    push.direction: [forward, lateral]
    push.offset: [0.0, 0.025, 0.05, 0.075, 0.1, 0.125]
summary:
  plots:
    - {type: line, x: push.offset, y: [unconstrained_zmp_outside_m, constrained_zmp_outside_m], hue: push.direction,
       title: "flat walk: ZMP outside the support polygon",
       xlabel: "initial DCM offset [m]", ylabel: "largest ZMP distance outside the polygon [m]",
       names: {unconstrained_zmp_outside_m: unconstrained, constrained_zmp_outside_m: ZMP-constrained}}
    - {type: line, x: push.offset, y: [unconstrained_dcm_error_end_m, constrained_dcm_error_end_m],
       hue: push.direction, logy: true, title: "flat walk: DCM error at the end of the window",
       xlabel: "initial DCM offset [m]", ylabel: "DCM error at the end of the window [m]",
       names: {unconstrained_dcm_error_end_m: unconstrained, constrained_dcm_error_end_m: ZMP-constrained}}
