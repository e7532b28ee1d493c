# romeo walks 12 steps on flat ground: configs/walk_flat.yaml (Talos) carried over by the leg-length ratio
# (lambda = 0.865 of Talos's): stride 0.30 lambda, CoM height the standing one: at 0.924 of it (as Talos's 0.81 of 0.877) the knees, bent further,
# need more than their 38 N m (the URDF's limit) to carry the robot;
# the paper's timing. Gains, swing clearance, touch-down force and step limits are the
# robot's defaults (dynamic similarity from Talos's tuning, robot.scaling).
name: romeo_walk_flat
kind: walk
description: romeo, 12 steps of 0.26 m on flat ground, step 1.6 s, double support 0.32 s
robot: romeo
footsteps:
  generator: {type: walk, n_steps: 12, stride: 0.26, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.66, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
mpc: {horizon: 100, vrp_weight: 1.0, input_weight: 1.0e-4, terminal_dcm_weight: 1.0e+6}
walking: {replan: double_support, preview_steps: 3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
