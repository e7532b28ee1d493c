# The classics on the paper's Fig. 6 course, side by side: the same walking controller (PI law,
# whole-body QP) tracks the plans of planner.method tvdcm (base walk), constant_dcm (Englsberger et
# al. 2015), preview (Kajita et al. 2003) and lmpc (Wieber 2006), each re-planned at every double
# support from the measured state. Everything else is configs/fig6_cinder_blocks.yaml's:
# The paper's Sec. V experiment (Figs. 6-7): from the ground up a 0.075 m and a 0.15 m cinder-block
# level, across, and back down over 0.075 m to the ground. Step 1.6 s with 0.32 s double support,
# a 3-step preview planned at each double support from the measured DCM, PI gains k_xi = 2.0,
# k_Xi = 0.3. The footholds take their heights from the same terrain that MuJoCo simulates.
name: classics_fig6
kind: walk
description: the Fig. 6 course planned by the time-varying DCM, the constant-height DCM, preview control and linear MPC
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
planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}, backend: compiled}
mpc: {horizon: 100, vrp_weight: 1.0, input_weight: 1.0e-4, terminal_dcm_weight: 1.0e+6}
walking: {replan: double_support, preview_steps: 3}
swing: {clearance: 0.06}
dcm: {k_xi: 2.0, k_Xi: 0.3}
sim: {cone: elliptic, impratio: 10.0}   # pyramidal cones let a loaded sole creep ~6 mm per step up a block
video: {fps: 20, width: 512, height: 384}
variants:
  - {name: constant_dcm, planner: {method: constant_dcm, omega_mode: constant}}
  - {name: preview, planner: {method: preview, omega_mode: constant}}
  - {name: lmpc, planner: {method: lmpc, omega_mode: constant}}
