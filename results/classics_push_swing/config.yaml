# Pushes in swing, the classics side by side: 4 flat steps of 0.25 m, a base velocity change of
# 0.2-0.5 m/s forward, backward, inward (toward the swing leg) or outward at mid-swing of footstep 1,
# each walk planned by planner.method tvdcm, constant_dcm, preview or lmpc and re-planned from the
# measured state at every double support (the PI law alone acts between): 4 x 4 x 4 = 64 walks.
# Regenerates results/classics_push_swing/:
#   tvdcm run configs/classics_push_swing.yaml --workers 1        (~12 min on 2 shared cores)
name: classics_push_swing
kind: sweep
description: "pushes in swing (flat, 4 steps of 0.25 m), each planner.method"
base:
  kind: walk
  footsteps:
    generator: {type: walk, n_steps: 4, stride: 0.25, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
    final_ds_duration: 0.32
    final_hold: 0.5
  terrain: {friction: 0.8}
  planner: {dt: 0.005, com_height: 0.81, zmp: {ds_end: 0.0, ss_end: 0.0}}
  mpc: {horizon: 100, variant: unconstrained}
  walking: {replan: double_support}
  dcm: {k_xi: 2.0, k_Xi: 0.3}
  sim: {cone: elliptic, impratio: 10.0}
  video: {enabled: false}
  pushes: [{at: {step: 1, phase: single, fraction: 0.5}, direction: forward, speed: 0.1}]
sweep:
  grid:
    planner.method: [tvdcm, constant_dcm, preview, lmpc]
    pushes[0].direction: [forward, backward, inward, outward]
    pushes[0].speed: [0.2, 0.3, 0.4, 0.5]
summary:
  columns: [completed, fell, fall_time, footholds_reached, dcm_error_m.horizontal_max, landing_error_m.max,
            qp_failures, fallbacks]
  plots:
    - {type: map, x: "pushes[0].speed", y: "pushes[0].direction", facet: planner.method, value: completed,
       title: "walk completed after a push at mid-swing", xlabel: "push [m/s]", ylabel: "direction"}
    - {type: rate, group: planner.method, value: completed, title: "walks completed, every push"}
