# g1 over Talos's Fig. 6 cinder-block course (configs/fig6_cinder_blocks.yaml) scaled by the leg
# length ratio lambda = 0.938: blocks 0.07 / 0.141 m high (0.075 / 0.15 lambda), stride 0.28 m (0.30 lambda),
# block edges midway between footholds (the soles centred on the tops); CoM height 0.6 m (0.924 of the
# standing one, 0.62 m, leaves the leg short of the step down);
# the paper's timing; the robot's default gains.
name: g1_blocks
kind: walk
description: g1 over 0.07 / 0.141 m cinder blocks (Fig. 6 course scaled by the leg), replanning at each double support
robot: g1
footsteps:
  generator: {type: walk, n_steps: 10, stride: 0.28, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
  final_ds_duration: 0.32
  final_hold: 1.0
terrain:
  friction: 0.8
  boxes:
    - {name: up_0.07, center: [0.45331, 0.0], size: [0.5600, 0.75], height: 0.07}
    - {name: top_0.141, center: [1.29331, 0.0], size: [1.1200, 0.75], height: 0.141}
    - {name: down_0.07, center: [2.13331, 0.0], size: [0.5600, 0.75], height: 0.07}
planner: {dt: 0.005, com_height: 0.6, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
mpc: {horizon: 100, vrp_weight: 1.0, input_weight: 1.0e-4, terminal_dcm_weight: 1.0e+6}
walking: {replan: double_support, preview_steps: 3}
sim: {cone: elliptic, impratio: 10.0}
video: {fps: 20, width: 512, height: 384}
