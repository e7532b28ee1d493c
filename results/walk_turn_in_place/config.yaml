# Talos turns 90 degrees to its left on the spot in six pairs of steps about the midpoint of its
# feet: the left foot opens 15 degrees, the right one closes beside it (at 30 degrees a pair the
# opening heel would land on the other sole).
name: walk_turn_in_place
kind: walk
description: a 90-degree left turn on the spot in 6 pairs of steps (12 footsteps)
footsteps:
  generator: {type: turn_in_place, n_steps: 6, angle_deg: 90, ds_duration: 0.32, ss_duration: 1.28}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
walking: {replan: double_support, preview_steps: 3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
