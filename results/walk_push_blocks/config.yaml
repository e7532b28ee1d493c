# A 0.3 m/s forward push in the middle of footstep 1's swing on the paper's cinder-block course
# (configs/fig6_cinder_blocks.yaml, MPC re-solved every tick). Footstep 1 lands 4.5 cm short of the
# edge between the 0.075 m and the 0.15 m block: with step adjustment the QP keeps every sole corner
# 2 cm inside one block top (or refuses) while it moves the footholds and the swing time; the
# variant takes the same push without adjustment. Regenerates results/walk_push_blocks/ with:
#   MUJOCO_GL=egl tvdcm run configs/walk_push_blocks.yaml
name: walk_push_blocks
kind: walk
description: "0.3 m/s forward push mid-swing on the Fig. 6 cinder blocks, with step adjustment"
footsteps:
  generator: {type: walk, n_steps: 10, stride: 0.30, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain:
  friction: 0.8
  boxes:
    - {name: up_0.075, center: [0.44115, 0.0], size: [0.6, 0.8], height: 0.075}
    - {name: top_0.15, center: [1.34115, 0.0], size: [1.2, 0.8], height: 0.15}
    - {name: down_0.075, center: [2.24115, 0.0], size: [0.6, 0.8], height: 0.075}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}}
mpc: {horizon: 100, vrp_weight: 1.0, input_weight: 1.0e-4, terminal_dcm_weight: 1.0e+6}
walking: {replan: every_tick, step_adjustment: {enabled: true}}
swing: {clearance: 0.06}
dcm: {k_xi: 2.0, k_Xi: 0.3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
pushes: [{at: {step: 1, phase: single, fraction: 0.5}, direction: forward, speed: 0.3}]
variants:
  - {name: no_adjustment, walking: {step_adjustment: {enabled: false}}}
