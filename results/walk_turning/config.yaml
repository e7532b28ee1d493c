# Talos walks 10 steps of 0.25 m along a left turn of 1.5 m radius (about 95 degrees), the feet
# and the pelvis yawing with the path.
name: walk_turning
kind: walk
description: 10 steps of 0.25 m on a 1.5 m radius left turn, flat ground
footsteps:
  generator: {type: walk, n_steps: 10, stride: 0.25, turn_radius: 1.5, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
walking: {replan: double_support, preview_steps: 3}
sim: {cone: elliptic, impratio: 10.0}   # pyramidal cones let a loaded sole creep ~6 mm per step up a block
video: {fps: 20, width: 512, height: 384}
