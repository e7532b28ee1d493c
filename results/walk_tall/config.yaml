# The Fig. 6 course (0.075 / 0.15 m cinder blocks) walked 0.03 m taller: CoM 0.84 m above the stance
# foot instead of 0.81 m. What limits the height is the step down: at touch-down the stance leg
# would need 0.709 m from hip to ankle at 0.85 m (the leg reaches 0.705 m, knee straight), so half
# of each drop is taken during the swing onto it (planner.com_height_descent). Measured: at 0.84 m
# without the descent the walk completes with an 8.2 cm DCM error peak (knee near-straight at the
# step down); at 0.86 m with it, 5.2 cm.
name: walk_tall
kind: walk
description: the Fig. 6 cinder-block course with the CoM 0.03 m higher (0.84 m), half of each step down taken in the swing
footsteps:
  generator: {type: walk, n_steps: 10, stride: 0.30, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain:
  friction: 0.8
  boxes:   # x-extents: [0.141, 0.741], [0.741, 1.941], [1.941, 2.541]; two footholds per 0.6 m of block
    - {name: up_0.075, center: [0.44115, 0.0], size: [0.6, 0.8], height: 0.075}
    - {name: top_0.15, center: [1.34115, 0.0], size: [1.2, 0.8], height: 0.15}
    - {name: down_0.075, center: [2.24115, 0.0], size: [0.6, 0.8], height: 0.075}
planner: {dt: 0.005, com_height: 0.84, com_height_descent: {fraction: 0.5}, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
mpc: {horizon: 100, vrp_weight: 1.0, input_weight: 1.0e-4, terminal_dcm_weight: 1.0e+6}
walking: {replan: double_support, preview_steps: 3}
swing: {clearance: 0.06}
dcm: {k_xi: 2.0, k_Xi: 0.3}
sim: {cone: elliptic, impratio: 10.0}   # pyramidal cones let a loaded sole creep ~6 mm per step up a block
video: {fps: 20, width: 512, height: 384}
