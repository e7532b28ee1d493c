# Talos climbs 4 stairs of 0.10 m rise and 0.28 m tread, one foot per tread, and walks 4 back down
# to the ground. The stairs generator builds the treads (no boxes listed); on the way down half of
# each drop is taken during the swing onto it (planner.com_height_descent).
name: walk_stairs
kind: walk
description: 4 stairs up and 4 down, 0.10 m rise, 0.28 m tread (treads built by the generator)
footsteps:
  generator: {type: stairs, n_steps: 4, rise: 0.10, stride: 0.28, down_steps: 4, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled,
          com_height_descent: {fraction: 0.5}}
walking: {replan: double_support, preview_steps: 3}
swing: {clearance: 0.06}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
