# icub on 100 random cinder-block courses (seeded), configs/walk_random_blocks.yaml scaled by the leg
# length ratio lambda = 0.619: 6 footholds each on blocks 0-0.093 m high (0-0.15 lambda), strides
# 0.124-0.217 m (0.20-0.35 lambda), block yaw within 15 degrees, heading changes within 10 degrees per
# step; the unconstrained MPC re-solved every tick; CoM height 0.46 m, the standing one (its knees cannot lift it onto a block from lower), lowered onto steps down.
# Regenerates results/icub_random_blocks/:
#   tvdcm run configs/robots/icub_random_blocks.yaml --serial
name: icub_random_blocks
kind: sweep
description: "icub: random cinder-block courses"
base:
  kind: walk
  robot: icub
  footsteps:
    generator: {type: random_blocks, seed: 0, n_steps: 6, stride: [0.124, 0.217], heights: [0.0, 0.093],
                block_yaw_deg: 15, turn_deg: 10, ds_duration: 0.32, ss_duration: 1.28}
    final_hold: 0.5
  terrain: {friction: 0.8}
  planner: {dt: 0.005, com_height: 0.46, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, com_height_descent: {fraction: 1.0}}
  mpc: {horizon: 100, variant: unconstrained}
  walking: {replan: every_tick}
  sim: {cone: elliptic, impratio: 10.0}
  video: {enabled: false}
sweep:
  random: {n: 100, seed: 2026, axes: {footsteps.generator.seed: {integers: [0, 1000000]}}}
summary:
  columns: [completed, fell, fall_time, fall_reason, footholds_reached, dcm_error_m.horizontal_rms,
            dcm_error_m.horizontal_max, landing_error_m.max, stance_slip_m.max, qp_failures, fallbacks]
