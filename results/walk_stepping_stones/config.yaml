# Stepping stones (issue 27): from the ground up onto five 0.25 x 0.20 m stones 0.10 m high, one foot
# per stone, 0.10 m gaps between consecutive stones (stride 0.35 m), then back down 0.10 m to the
# ground, where the feet close. The footholds take their heights from the terrain that MuJoCo
# simulates (the stones sit 2 cm beyond the 0.21 m sole at heel and toe). The step down off the last
# stone lands ~0.13 s late: with the reference held at the swing's end the DCM error reached 9.0 cm
# there; the late swing's extended single support (control/walking/late_swing.py) keeps it < 1 cm.
# Regenerates results/walk_stepping_stones/ with:
#   tvdcm run configs/walk_stepping_stones.yaml --no-video
name: walk_stepping_stones
kind: walk
description: five 0.25 x 0.20 m stepping stones 0.10 m high with 0.10 m gaps, then down to the ground
footsteps:
  generator: {type: walk, n_steps: 6, stride: 0.35, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain:
  friction: 0.8
  boxes:   # centred on the soles of footsteps 0-4 (x = 0.341 + 0.35 i, y = -/+0.085)
    - {name: stone_0, center: [0.34115, -0.08518], size: [0.25, 0.20], height: 0.10}
    - {name: stone_1, center: [0.69115, 0.08482], size: [0.25, 0.20], height: 0.10}
    - {name: stone_2, center: [1.04115, -0.08518], size: [0.25, 0.20], height: 0.10}
    - {name: stone_3, center: [1.39115, 0.08482], size: [0.25, 0.20], height: 0.10}
    - {name: stone_4, center: [1.74115, -0.08518], size: [0.25, 0.20], height: 0.10}
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
mpc: {horizon: 100}
walking: {replan: double_support, preview_steps: 3}
swing: {clearance: 0.06}   # a late foot approaches the stone at the default touch-down speed (control/walking/late_descent.py)
dcm: {k_xi: 2.0, k_Xi: 0.3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
