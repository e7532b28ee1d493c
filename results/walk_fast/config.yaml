# Stretch: faster gaits on flat ground. The base walk takes 1.0 s steps with 0.2 s double support;
# the variants shorten the step until the robot no longer walks (the fastest that completes is
# reported in comparison.json). 8 steps of 0.25 m. swing.transfer_delay 0.05 (default 0.15): the
# foot moves sideways over 90 % of the swing instead of 70 %, which on a 0.32 s swing is 0.29 s
# instead of 0.22 s for a 0.5 m transfer: the swing leg's peak acceleration (5.77 x 0.5 / t^2, 60
# m/s^2 at 0.22 s) falls by 40 %, and with it the push on the body that the LIP model does not see:
# at 0.4 s steps the DCM error peaked mid-swing at 8.3 cm with 0.15, 2.8 cm with 0.05 (on flat
# ground there is no block edge for the early horizontal motion to clip).
name: walk_fast
kind: walk
description: faster gaits on flat ground, 1.0 s steps (0.2 s double support) and shorter
footsteps:
  generator: {type: walk, n_steps: 8, stride: 0.25, ds_duration: 0.2, ss_duration: 0.8, close_feet: true}
  final_ds_duration: 0.2
  final_hold: 1.0
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
walking: {replan: double_support, preview_steps: 3}
swing: {clearance: 0.05, transfer_delay: 0.05}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
variants:
  - {name: step_0.8s, footsteps: {generator: {ds_duration: 0.16, ss_duration: 0.64}, final_ds_duration: 0.16}}
  - {name: step_0.7s, footsteps: {generator: {ds_duration: 0.14, ss_duration: 0.56}, final_ds_duration: 0.14}}
  - {name: step_0.6s, footsteps: {generator: {ds_duration: 0.12, ss_duration: 0.48}, final_ds_duration: 0.12}}
  - {name: step_0.5s, footsteps: {generator: {ds_duration: 0.10, ss_duration: 0.40}, final_ds_duration: 0.10}}
  - {name: step_0.4s, footsteps: {generator: {ds_duration: 0.08, ss_duration: 0.32}, final_ds_duration: 0.08}}
