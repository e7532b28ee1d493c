# Five stairs of 0.15 m rise and 0.30 m run, heel-to-toe ZMP, feet closed on the top stair.
name: stairs_up
kind: plan
footsteps:
  generator: {type: stairs, n_steps: 5, rise: 0.15, stride: 0.30, close_feet: true, ds_duration: 0.4, ss_duration: 0.8}
  final_hold: 1.0
planner:
  dt: 0.005
  com_height: 0.85
  zmp: {ds_end: -0.03, ss_end: 0.06}
