# Unconstrained vs ZMP-constrained MPC under an initial DCM push, flat walk (4 steps of 0.25 m).
# Window N = 100 (0.5 s) at the start of the plan; push 0 .. 0.125 m forward and lateral.
# Regenerates results/mpc_push_flat/ with: tvdcm run configs/mpc_push_flat.yaml
name: mpc_push_flat
kind: mpc_push_sweep
description: "push sweep, flat walk (N = 100, margin 1 cm, daqp row generation)"
footsteps:
  generator: {type: flat, n_steps: 4, stride: 0.25}
  final_hold: 0.5
planner: {dt: 0.005, com_height: 0.85, mass: 90.0}
mpc: {horizon: 100, solver: riccati}
constrained:
  backend: daqp
  margin: 0.01
  timing_backends: [daqp, qpoases, osqp, proxqp, hpipm]
sweep:
  offsets: [0.0, 0.025, 0.05, 0.075, 0.1, 0.125]
  directions: {forward: [1.0, 0.0], lateral: [0.0, 1.0]}
