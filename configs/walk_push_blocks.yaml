# A 0.3 m/s forward push in the middle of a swing on a random cinder-block course (seed 851852 of
# configs/walk_random_blocks.yaml): with step adjustment the next footholds move, each onto a block
# top (the QP keeps every sole corner 2 cm inside a candidate block, or refuses); the variant
# walks the same course and push without adjustment. Regenerates results/walk_push_blocks/ with:
#   tvdcm run configs/walk_push_blocks.yaml
name: walk_push_blocks
kind: walk
description: "0.3 m/s forward push mid-swing on cinder blocks, with step adjustment"
footsteps:
  generator: {type: random_blocks, seed: 851852, n_steps: 6, stride: [0.20, 0.35], heights: [0.0, 0.15],
              block_yaw_deg: 15, turn_deg: 10, ds_duration: 0.32, ss_duration: 1.28}
  final_hold: 0.5
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.76, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}}
mpc: {horizon: 100}
walking: {replan: every_tick, step_adjustment: {enabled: true}}
dcm: {k_xi: 2.0, k_Xi: 0.3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
pushes: [{at: {step: 2, phase: single, fraction: 0.5}, direction: forward, speed: 0.3}]
variants:
  - {name: no_adjustment, walking: {step_adjustment: {enabled: false}}}
