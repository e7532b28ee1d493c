# Paper Fig. 2, 4 and 5: 4 forward steps up blocks of 0.07, 0.14, 0.21, 0.28 m while turning,
# 1 s steps (0.33 s double / 0.67 s single support), CoM 0.85 m above the stance foot, dt = 5 ms.
# Unconstrained vs ZMP-constrained MPC under an initial DCM push on this plan.
# Regenerates results/mpc_push_fig4/ with: tvdcm run configs/mpc_push_fig4.yaml
name: mpc_push_fig4
kind: mpc_push_sweep
description: "push sweep, Fig. 4 plan: blocks while turning (N = 100, margin 1 cm)"
footsteps:
  sole: {heel: 0.10, toe: 0.12, width: 0.13}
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
sweep:
  offsets: [0.0, 0.025, 0.05, 0.075, 0.1, 0.125]
  directions: {forward: [1.0, 0.0], lateral: [0.0, 1.0]}
