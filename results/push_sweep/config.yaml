# Pushes in double support: a base velocity change at t = 1 s, forward (+x) and sideways (+y).
# Each case runs 5 s into results/push_sweep/<case>/; summary.json lists which ones survived.
name: push_sweep
kind: balance
scenario: stand
duration: 5.0
terrain:
  friction: 0.8
sim:
  timestep: 0.001
  control_decimation: 2
wbc:
  backend: daqp
dcm:
  k_xi: 2.0
  k_Xi: 0.3
cases:
  - {name: fwd_0.1, pushes: [{time: 1.0, delta_velocity: [0.1, 0.0, 0.0]}]}
  - {name: fwd_0.2, pushes: [{time: 1.0, delta_velocity: [0.2, 0.0, 0.0]}]}
  - {name: fwd_0.3, pushes: [{time: 1.0, delta_velocity: [0.3, 0.0, 0.0]}]}
  - {name: side_0.1, pushes: [{time: 1.0, delta_velocity: [0.0, 0.1, 0.0]}]}
  - {name: side_0.2, pushes: [{time: 1.0, delta_velocity: [0.0, 0.2, 0.0]}]}
  - {name: side_0.3, pushes: [{time: 1.0, delta_velocity: [0.0, 0.3, 0.0]}]}
  # beyond the issue's range: where double-support balance without stepping ends
  - {name: back_0.3, pushes: [{time: 1.0, delta_velocity: [-0.3, 0.0, 0.0]}]}
  - {name: fwd_0.4, pushes: [{time: 1.0, delta_velocity: [0.4, 0.0, 0.0]}]}
  - {name: side_0.5, pushes: [{time: 1.0, delta_velocity: [0.0, 0.5, 0.0]}]}
  - {name: side_0.6, pushes: [{time: 1.0, delta_velocity: [0.0, 0.6, 0.0]}]}
