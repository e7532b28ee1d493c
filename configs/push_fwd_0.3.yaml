# A single 0.3 m/s forward push in double support at t = 1 s (the sweep runs all six).
name: push_fwd_0.3
kind: balance
scenario: stand
duration: 5.0
terrain:
  friction: 0.8
pushes:
  - {time: 1.0, delta_velocity: [0.3, 0.0, 0.0]}
