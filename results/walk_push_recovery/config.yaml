# The recovery of issue 15's video: a 0.6 m/s forward push in the middle of footstep 1's swing on
# flat ground. With step adjustment the swing lands early and long, the next foothold follows; the
# variant takes the same push without adjustment. Fig. 7-style traces of both, the footholds, and
# an mp4 of the recovery. Regenerates results/walk_push_recovery/ with:
#   tvdcm run configs/walk_push_recovery.yaml
name: walk_push_recovery
kind: walk
description: "0.6 m/s forward push mid-swing on flat ground, with step adjustment"
footsteps:
  generator: {type: walk, n_steps: 4, stride: 0.25, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 0.5
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}}
mpc: {horizon: 100}
walking: {replan: every_tick, step_adjustment: {enabled: true}}
dcm: {k_xi: 2.0, k_Xi: 0.3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 30, width: 640, height: 480}
pushes: [{at: {step: 1, phase: single, fraction: 0.5}, direction: forward, speed: 0.6}]
variants:
  - {name: no_adjustment, walking: {step_adjustment: {enabled: false}}}
