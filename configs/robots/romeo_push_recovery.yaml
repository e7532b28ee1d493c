# romeo pushed forward at 0.56 m/s (Talos's 0.6 m/s of configs/walk_push_recovery.yaml times sqrt(lambda),
# lambda = 0.865 the leg length ratio) in the middle of footstep 1's swing, stride 0.22 m (0.25 lambda);
# step timing 1/omega-scaled (ds 0.28 s, ss 1.11 s: Talos's 0.32 / 1.28 s times omega_talos / omega, omega =
# sqrt(g / z) of the standing CoM heights), so that the DCM diverges as much before the adjusted
# touch-down as Talos's does; with step adjustment, and the same push without it.
# Step adjustment within what Romeo's swing leg can do: no adjusted touch-down sooner than 0.35 s
# ahead (min_remaining; with the 1/omega-scaled default, 0.17 s, the swing hip pitch and knee sit at
# their 46.6 / 38.2 N m, the foot skims the ground and lands late) and footholds at most 0.40 m ahead
# of the stance foot (max_forward; with the leg-scaled 0.43 m the second adjusted step moves the foot
# 0.84 m in 0.73 s: it drags, strikes and the stance foot slips 8 cm). Either default alone falls.
name: romeo_push_recovery
kind: walk
description: "romeo: 0.56 m/s forward push mid-swing on flat ground, with step adjustment"
robot: romeo
footsteps:
  generator: {type: walk, n_steps: 4, stride: 0.22, ds_duration: 0.28, ss_duration: 1.11, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 0.5
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.66, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}}
mpc: {horizon: 100}
walking: {replan: every_tick, step_adjustment: {enabled: true, min_remaining: 0.35, max_forward: 0.4}}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 30, width: 640, height: 480}
pushes: [{at: {step: 1, phase: single, fraction: 0.5}, direction: forward, speed: 0.56}]
variants:
  - {name: no_adjustment, walking: {step_adjustment: {enabled: false}}}
