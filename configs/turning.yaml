# Eight steps on a 1 m radius turn to the left, flat ground, flat-footed ZMP.
name: turning
kind: plan
footsteps:
  generator: {type: turning, n_steps: 8, stride: 0.2, turn_radius: 1.0, first_side: left, close_feet: true}
  final_hold: 0.5
planner:
  dt: 0.005
  zmp: {ss_end: 0.0}
