# Talos side-steps 0.10 m to its left four times: the left foot steps out, the right one closes.
name: walk_side_steps
kind: walk
description: 4 side steps of 0.10 m to the left on flat ground (8 footsteps)
footsteps:
  generator: {type: side_steps, n_steps: 4, lateral: 0.10, ds_duration: 0.32, ss_duration: 1.28}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
walking: {replan: double_support, preview_steps: 3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
