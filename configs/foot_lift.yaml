# Single support as walking needs it: shift the CoM over the left sole, lift the right foot 5 cm
# and put it down, come back, then the same on the other side.
name: foot_lift
kind: balance
scenario: weight_shift
duration: 14.0
weight_shift:
  move_time: 1.5
  hold_time: 1.6     # lift-off 0.25 s into the hold, touch-down 0.25 s before its end
  fraction: 1.0
  cycles: 1
  lift_height: 0.05  # [m]
terrain:
  friction: 0.8
