# Pushes in double support: a base velocity change at t = 1 s, forward, backward and sideways.
# Each case runs 5 s of balance; the table says which ones survived (10 cases).
# Regenerates results/push_sweep/ with: tvdcm run configs/push_sweep.yaml
name: push_sweep
kind: sweep
description: "balance: pushes at t = 1 s in double support"
base:
  kind: balance
  scenario: stand
  duration: 5.0
  frames: false
  terrain: {friction: 0.8}
  sim: {timestep: 0.001, control_decimation: 2}
  wbc: {backend: daqp}
  dcm: {k_xi: 2.0, k_Xi: 0.3}
  pushes: [{time: 1.0, delta_velocity: [0.0, 0.0, 0.0]}]
sweep:
  zip:  # forward 0.1-0.4, sideways 0.1-0.6, backward 0.3 [m/s]
    pushes[0].delta_velocity[0]: [0.1, 0.2, 0.3, 0.0, 0.0, 0.0, -0.3, 0.4, 0.0, 0.0]
    pushes[0].delta_velocity[1]: [0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0.0, 0.0, 0.5, 0.6]
summary:
  columns: [survived, fall_time, dcm_error_max_m, com_max_excursion_m, qp_failures, fallbacks]
  plots:
    - {type: map, x: "pushes[0].delta_velocity[0]", y: "pushes[0].delta_velocity[1]", value: survived,
       title: "balance: survival of a push at t = 1 s", xlabel: "forward push [m/s]", ylabel: "sideways push [m/s]"}
