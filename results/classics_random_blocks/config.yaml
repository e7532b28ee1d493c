# The classics on random cinder-block courses (seeded), side by side: each course walked by the same
# walking controller tracking the plans of planner.method tvdcm, constant_dcm (Englsberger et al.
# 2015), preview (Kajita et al. 2003) and lmpc (Wieber 2006), re-planned at every double support,
# for blocks up to 0.0375, 0.075, 0.1125 and 0.15 m high (6 courses each, the same 6 seeds at every
# height): 96 walks. Courses as configs/walk_random_blocks.yaml's (6 footholds, strides 0.20-0.35 m,
# block yaw within 15 degrees, heading changes within 10 degrees per step, CoM 0.76 m). A course the
# legs cannot reach is refused for every method alike. Regenerates results/classics_random_blocks/:
#   tvdcm run configs/classics_random_blocks.yaml --workers 1        (~20 min on 2 shared cores)
#   python scripts/plot_success_vs_height.py results/classics_random_blocks   (rate_vs_height.png)
name: classics_random_blocks
kind: sweep
description: "random cinder-block courses planned by the time-varying DCM and the classics"
base:
  kind: walk
  footsteps:
    generator: {type: random_blocks, seed: 0, n_steps: 6, stride: [0.20, 0.35], heights: [0.0, 0.15],
                block_yaw_deg: 15, turn_deg: 10, ds_duration: 0.32, ss_duration: 1.28}
    final_hold: 0.5
  terrain: {friction: 0.8}
  planner: {dt: 0.005, com_height: 0.76, zmp: {ds_end: 0.0, ss_end: 0.0}}
  mpc: {horizon: 100, variant: unconstrained}
  walking: {replan: double_support}
  dcm: {k_xi: 2.0, k_Xi: 0.3}
  sim: {cone: elliptic, impratio: 10.0}
  video: {enabled: false}
sweep:
  grid:
    planner.method: [tvdcm, constant_dcm, preview, lmpc]
    footsteps.generator.heights[1]: [0.0375, 0.075, 0.1125, 0.15]
  random: {n: 6, seed: 31, axes: {footsteps.generator.seed: {integers: [0, 1000000]}}}
summary:
  columns: [completed, fell, fall_time, fall_reason, footholds_reached, dcm_error_m.horizontal_rms,
            dcm_error_m.horizontal_max, landing_error_m.max, stance_slip_m.max, qp_failures, fallbacks]
  plots:
    - {type: rate, group: planner.method, value: completed, title: "random block courses walked to the end"}
