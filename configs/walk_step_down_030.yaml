# Stepping down 0.30 m at once: from a 0.30 m platform straight to the ground, at the paper's timing
# (step 1.6 s). With the nominal CoM height (the CoM stays com_height above the platform foot until
# the touch-down) the first step is refused before anything runs: out of reach (the lower hip 0.837 m
# from its ankle, the leg reaches 0.705 m). planner.com_height_descent.fraction = 0.5 lowers the CoM
# by half of the drop (0.15 m) during the swing onto the ground, the rest in the next single
# support: at touch-down the hip is 0.689 m from the ankle. Base: that nominal quintic height
# (unconstrained); variant omega_bounds: the omega/height NLP re-plans any preview whose omega drops
# below rho = 3.3 1/s or whose omega^2 - omega_dot drops below beta = 10.5 1/s^2 (the nominal plan
# reaches 3.24 1/s and 10.28 1/s^2). The bounds of walk_step_down (3.4, 11.5) are infeasible here:
# in the double support after the touch-down the CoM is 0.91 m above the ground foot's eCMP, and at
# rest omega^2 - omega_dot = g / 0.91 = 10.8 < 11.5 (IPOPT: Infeasible_Problem_Detected at the
# second replan; lowering the CoM that fast would need zdd < 0, which lowers it further).
# Regenerates results/walk_step_down_030/ with: MUJOCO_GL=egl tvdcm run configs/walk_step_down_030.yaml
name: walk_step_down_030
kind: walk
description: one 0.30 m step down, CoM lowered during the swing; nominal CoM height vs the omega/height NLP (omega > rho, omega^2 - omega_dot > beta)
footsteps:
  generator: {type: walk, n_steps: 4, stride: 0.25, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 0.5
terrain:
  friction: 0.8
  boxes:
    - {name: platform_0.30, center: [-0.28, 0.0], size: [0.8, 0.8], height: 0.30}
planner: {dt: 0.005, com_height: 0.76, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0},
          com_height_descent: {fraction: 0.5}}
mpc: {horizon: 100}
walking: {replan: double_support}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384, variants: true}
variants:
  - {name: omega_bounds, mpc: {variant: omega_bounds, bounds: {rho: 3.3, beta: 10.5}}}
