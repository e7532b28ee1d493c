# Survival map of balance pushes: 8 forward/backward x 5 sideways base velocity changes at t = 1 s,
# 3 s per case (40 cases). The benchmark of the sweep engine (scripts/bench_sweep.py) runs it.
# Regenerates results/push_map/ with: tvdcm run configs/push_map.yaml
name: push_map
kind: sweep
description: "balance: push survival map"
base:
  kind: balance
  scenario: stand
  duration: 3.0
  frames: false
  terrain: {friction: 0.8}
  sim: {timestep: 0.001, control_decimation: 2}
  wbc: {backend: daqp}
  dcm: {k_xi: 2.0, k_Xi: 0.3}
  pushes: [{time: 1.0, delta_velocity: [0.0, 0.0, 0.0]}]
sweep:
  grid:
    pushes[0].delta_velocity[0]: [-0.4, -0.3, -0.2, -0.1, 0.1, 0.2, 0.3, 0.4]
    pushes[0].delta_velocity[1]: [0.0, 0.15, 0.3, 0.45, 0.6]
summary:
  columns: [survived, fall_time, dcm_error_max_m, com_max_excursion_m, qp_failures, fallbacks]
  plots:
    - {type: map, x: "pushes[0].delta_velocity[0]", y: "pushes[0].delta_velocity[1]", value: survived,
       title: "balance: survival of a push at t = 1 s (3 s per case)", xlabel: "forward push [m/s]",
       ylabel: "sideways push [m/s]"}
    - {type: map, x: "pushes[0].delta_velocity[0]", y: "pushes[0].delta_velocity[1]", value: dcm_error_max_m,
       title: "balance: largest DCM error after the push [m]", xlabel: "forward push [m/s]",
       ylabel: "sideways push [m/s]"}
