# Talos walks 6 steps of 0.20 m backwards on flat ground and stops (a negative stride), replanning a
# 3-step preview at each double support, paper timing.
name: walk_backward
kind: walk
description: 6 steps of 0.20 m backwards on flat ground (step 1.6 s, double support 0.32 s)
footsteps:
  generator: {type: walk, n_steps: 6, stride: -0.20, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
walking: {replan: double_support, preview_steps: 3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
