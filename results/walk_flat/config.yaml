# Talos walks 12 steps of 0.30 m on flat ground and stops, replanning a 3-step preview at each
# double support (the measured DCM enters the MPC of eqs. 18-19); variants: the MPC re-solved at
# every control tick, and constant omega.
name: walk_flat
kind: walk
description: 12 steps of 0.30 m on flat ground, paper timing (step 1.6 s, double support 0.32 s)
footsteps:
  generator: {type: walk, n_steps: 12, stride: 0.30, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
mpc: {horizon: 100, vrp_weight: 1.0, input_weight: 1.0e-4, terminal_dcm_weight: 1.0e+6}
walking: {replan: double_support, preview_steps: 3}
swing: {clearance: 0.06}
dcm: {k_xi: 2.0, k_Xi: 0.3}
sim: {cone: elliptic, impratio: 10.0}   # pyramidal cones let a loaded sole creep ~6 mm per step up a block
video: {fps: 20, width: 512, height: 384}
variants:
  - {name: every_tick, walking: {replan: every_tick}}
  - {name: constant_omega, planner: {omega_mode: constant}}
