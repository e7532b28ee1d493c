# Stepping down: from a 0.30 m platform onto a 0.15 m block (two footholds) and down to the ground,
# two drops of 0.15 m at the paper's timing (step 1.6 s). Base: the nominal quintic CoM height
# (unconstrained); variant omega_bounds: the omega/height NLP re-plans any preview whose omega drops
# below rho = 3.4 1/s or whose omega^2 - omega_dot drops below beta = 11.5 1/s^2 (the nominal plan
# reaches 3.24 1/s and 10.3 1/s^2 on each drop).
# A single 0.30 m drop is refused before anything runs: out of Talos' reach at touch-down (hip 0.84 m
# from the ankle at com_height 0.76 m, 0.74 m at 0.66 m; the leg reaches 0.705 m).
# Regenerates results/walk_step_down/ with: MUJOCO_GL=egl tvdcm run configs/walk_step_down.yaml
name: walk_step_down
kind: walk
description: two 0.15 m steps down, nominal CoM height vs the omega/height NLP (omega > rho, omega^2 - omega_dot > beta)
footsteps:
  generator: {type: walk, n_steps: 4, stride: 0.25, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 0.5
terrain:
  friction: 0.8
  boxes:
    - {name: platform_0.30, center: [-0.28, 0.0], size: [0.8, 0.8], height: 0.30}
    - {name: block_0.15, center: [0.37, 0.0], size: [0.5, 0.8], height: 0.15}
planner: {dt: 0.005, com_height: 0.76, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}}
mpc: {horizon: 100}
walking: {replan: double_support}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384, variants: true}
variants:
  - {name: omega_bounds, mpc: {variant: omega_bounds, bounds: {rho: 3.4, beta: 11.5}}}
