# Tall cinder blocks (issue 27): one foot per block, up 0.10 and 0.20 m and back down to the ground,
# each foot changing height by 0.10 m per step (stride 0.30 m, step 1.6 s). The cinder_blocks
# generator builds a block under each raised foothold (no boxes listed). Both step-downs land ~0.1 s
# late: with the reference held at the swing's end the DCM error reached 7.0 cm there; the late
# swing's extended single support keeps it < 1 cm. Regenerates results/walk_blocks_tall/ with:
#   tvdcm run configs/walk_blocks_tall.yaml --no-video
name: walk_blocks_tall
kind: walk
description: cinder blocks 0.10 / 0.20 m up and down, one foot per block (blocks built by the generator)
footsteps:
  generator: {type: cinder_blocks, heights: [0.10, 0.10, 0.20, 0.20, 0.10, 0.10, 0.0], stride: 0.30,
              ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain: {friction: 0.8}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
mpc: {horizon: 100}
walking: {replan: double_support, preview_steps: 3}
swing: {clearance: 0.06}   # a late foot approaches the block at the default touch-down speed (control/walking/late_descent.py)
dcm: {k_xi: 2.0, k_Xi: 0.3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
