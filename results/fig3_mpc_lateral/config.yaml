# Paper Fig. 3: lateral DCM and VRP for a 2-step plan. Reverse-time RK2 over a 2.0 s horizon
# (2 x (0.3 s double + 0.55 s single support) + 0.3 s final double support), MPC over the first
# 0.5 s with N = 100, Q = I, R = 1e-4 I, F = 1e6 S_N, initial DCM velocity 0 (standing -> stepping).
# Regenerates results/fig3_mpc_lateral/ with: tvdcm run configs/fig3_mpc_lateral.yaml
name: fig3_mpc_lateral
kind: mpc_fig3
footsteps:
  generator: {type: flat, n_steps: 2, stride: 0.25, ds_duration: 0.3, ss_duration: 0.55}
  final_ds_duration: 0.3
planner: {dt: 0.005, com_height: 0.85, mass: 90.0}
mpc:
  horizon: 100
  vrp_weight: 1.0
  input_weight: 1.0e-4
  terminal_dcm_weight: 1.0e+6
  terminal_dcm_velocity_weight: 1.0e+6
  solver: riccati
initial:
  dcm: standing          # the initial CoM at rest: DCM = CoM
  dcm_velocity: [0.0, 0.0, 0.0]
