# Six 0.25 m steps on flat ground, feet closed at the end. Plan only.
name: flat_walk
kind: plan
footsteps:
  generator: {type: flat, n_steps: 6, stride: 0.25, close_feet: true}
  final_hold: 1.0
planner: {dt: 0.005, com_height: 0.85, mass: 90.0}
