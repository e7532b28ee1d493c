# Shift the CoM over the left sole, back, over the right sole, back (twice), both feet on the ground.
name: weight_shift
kind: balance
scenario: weight_shift
duration: 22.0
weight_shift:
  move_time: 1.5   # [s] min-jerk transfer
  hold_time: 1.0   # [s] hold at each waypoint
  fraction: 1.0    # 1.0 = CoM right above the sole centre
  cycles: 2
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
