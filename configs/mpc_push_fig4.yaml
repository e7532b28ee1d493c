# Paper Fig. 2, 4 and 5: 4 forward steps up blocks of 0.07, 0.14, 0.21, 0.28 m while turning,
# 1 s steps (0.33 s double / 0.67 s single support), CoM 0.85 m above the stance foot, dt = 5 ms.
# Unconstrained vs ZMP-constrained MPC under an initial DCM push on this plan: 12 cases.
# Regenerates results/mpc_push_fig4/ with: tvdcm run configs/mpc_push_fig4.yaml
name: mpc_push_fig4
kind: sweep
description: 'push sweep, Fig. 4 plan: blocks while turning (N = 100, margin 1 cm)'
base:
  kind: mpc_push
  footsteps:
    sole: {heel: 0.1, toe: 0.12, width: 0.13}
    generator:
      type: cinder_blocks
      heights: [0.07, 0.14, 0.21, 0.28]
      stride: 0.28
      step_width: 0.2
      turn_radius: 1.5
      ds_duration: 0.33
      ss_duration: 0.67
      first_side: right
    final_ds_duration: 0.33
    final_hold: 1.0
  planner:
    dt: 0.005
    com_height: 0.85
    mass: 90.0
    omega_mode: time_varying
    zmp: {ds_end: 0.0, ss_end: 0.05}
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
       title: "Fig. 4 plan: ZMP outside the support polygon",
       xlabel: "initial DCM offset [m]", ylabel: "largest ZMP distance outside the polygon [m]",
       names: {unconstrained_zmp_outside_m: unconstrained, constrained_zmp_outside_m: ZMP-constrained}}
    - {type: line, x: push.offset, y: [unconstrained_dcm_error_end_m, constrained_dcm_error_end_m],
       hue: push.direction, logy: true, title: "Fig. 4 plan: DCM error at the end of the window",
       xlabel: "initial DCM offset [m]", ylabel: "DCM error at the end of the window [m]",
       names: {unconstrained_dcm_error_end_m: unconstrained, constrained_dcm_error_end_m: ZMP-constrained}}
