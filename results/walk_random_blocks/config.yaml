# 100 random cinder-block courses (seeded): 6 footholds each on blocks 0-0.15 m high, block yaw
# within 15 degrees, strides 0.20-0.35 m, heading changes within 10 degrees per step; each walked by
# the unconstrained and by the ZMP-constrained MPC (every tick): 200 walks. A failed course's seed
# (column footsteps.generator.seed of table.csv) replays it. The CoM walks 0.76 m above the
# stance sole: at 0.81 m, 35 of these 100 courses ask for more than the leg's reach (refused). Regenerates results/walk_random_blocks/:
#   tvdcm run configs/walk_random_blocks.yaml
name: walk_random_blocks
kind: sweep
description: "random cinder-block courses"
base:
  kind: walk
  footsteps:
    generator: {type: random_blocks, seed: 0, n_steps: 6, stride: [0.20, 0.35], heights: [0.0, 0.15],
                block_yaw_deg: 15, turn_deg: 10, ds_duration: 0.32, ss_duration: 1.28}
    final_hold: 0.5
  terrain: {friction: 0.8}
  planner: {dt: 0.005, com_height: 0.76, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}}
  mpc: {horizon: 100, variant: unconstrained}
  walking: {replan: every_tick}
  dcm: {k_xi: 2.0, k_Xi: 0.3}
  sim: {cone: elliptic, impratio: 10.0}
  video: {enabled: false}
sweep:
  grid:
    mpc.variant: [unconstrained, zmp_polygon]
  random: {n: 100, seed: 2026, axes: {footsteps.generator.seed: {integers: [0, 1000000]}}}
summary:
  columns: [completed, fell, fall_time, fall_reason, footholds_reached, dcm_error_m.horizontal_rms,
            dcm_error_m.horizontal_max, landing_error_m.max, stance_slip_m.max, constrained_mpc.active_solves,
            qp_failures, fallbacks]
  plots:
    - {type: rate, group: mpc.variant, value: completed, title: "random block courses walked to the end"}
