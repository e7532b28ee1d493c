# icub over Talos's Fig. 6 cinder-block course (configs/fig6_cinder_blocks.yaml) scaled by the leg
# length ratio lambda = 0.619: blocks 0.046 / 0.093 m high (0.075 / 0.15 lambda), stride 0.19 m (0.30 lambda),
# block edges midway between footholds (the soles centred on the tops); CoM height 0.46 m, the standing one
# (at 0.43 m the knees, 30 N m, cannot lift the robot onto a block);
# on the steps down the CoM descends 1 of the drop during the swing (planner.com_height_descent:
# at the nominal height the leg does not reach the lower block); the paper's timing; the robot's default gains.
name: icub_blocks
kind: walk
description: icub over 0.046 / 0.093 m cinder blocks (Fig. 6 course scaled by the leg), replanning at each double support
robot: icub
footsteps:
  generator: {type: walk, n_steps: 10, stride: 0.19, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain:
  friction: 0.8
  boxes:
    - {name: up_0.046, center: [0.30534, 0.0], size: [0.3800, 0.5], height: 0.046}
    - {name: top_0.093, center: [0.87534, 0.0], size: [0.7600, 0.5], height: 0.093}
    - {name: down_0.046, center: [1.44534, 0.0], size: [0.3800, 0.5], height: 0.046}
planner: {dt: 0.005, com_height: 0.46, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled, com_height_descent: {fraction: 1}}
mpc: {horizon: 100, vrp_weight: 1.0, input_weight: 1.0e-4, terminal_dcm_weight: 1.0e+6}
walking: {replan: double_support, preview_steps: 3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
