# romeo over Talos's Fig. 6 cinder-block course (configs/fig6_cinder_blocks.yaml) scaled by the leg
# length ratio lambda = 0.865: blocks 0.065 / 0.13 m high (0.075 / 0.15 lambda), stride 0.26 m (0.30 lambda),
# block edges midway between footholds (the soles centred on the tops); CoM height 0.66 m: the standing one: at 0.924 of it (as Talos's 0.81 of 0.877) the knees, bent further,
# need more than their 38 N m (the URDF's limit) to carry the robot;
# on the steps down the CoM descends 1 of the drop during the swing (planner.com_height_descent:
# at the nominal height the leg does not reach the lower block); the paper's timing; the robot's default gains.
name: romeo_blocks
kind: walk
description: romeo over 0.065 / 0.13 m cinder blocks (Fig. 6 course scaled by the leg), replanning at each double support
robot: romeo
footsteps:
  generator: {type: walk, n_steps: 10, stride: 0.26, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain:
  friction: 0.8
  boxes:
    - {name: up_0.065, center: [0.43276, 0.0], size: [0.5200, 0.69], height: 0.065}
    - {name: top_0.13, center: [1.21276, 0.0], size: [1.0400, 0.69], height: 0.13}
    - {name: down_0.065, center: [1.99276, 0.0], size: [0.5200, 0.69], height: 0.065}
planner: {dt: 0.005, com_height: 0.66, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled, com_height_descent: {fraction: 1}}
mpc: {horizon: 100, vrp_weight: 1.0, input_weight: 1.0e-4, terminal_dcm_weight: 1.0e+6}
walking: {replan: double_support, preview_steps: 3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
