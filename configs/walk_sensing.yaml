# Sensing on the paper's cinder-block course (Fig. 6): noisy joint encoders (positions and
# velocities), the DCM computed from the joint states estimated by the Kalman filter of Sec. V (or
# from the raw noisy ones), each for both MPC variants, re-solved every tick: 2 x 6 = 12 walks.
# Regenerates results/walk_sensing/ with: tvdcm run configs/walk_sensing.yaml
name: walk_sensing
kind: sweep
description: "encoder noise and the Kalman filter, cinder blocks"
base:
  kind: walk
  footsteps:
    generator: {type: walk, n_steps: 10, stride: 0.30, ds_duration: 0.32, ss_duration: 1.28, close_feet: true}
    final_ds_duration: 0.32
    final_hold: 1.0
  terrain:
    friction: 0.8
    boxes:
      - {name: up_0.075, center: [0.44115, 0.0], size: [0.6, 0.8], height: 0.075}
      - {name: top_0.15, center: [1.34115, 0.0], size: [1.2, 0.8], height: 0.15}
      - {name: down_0.075, center: [2.24115, 0.0], size: [0.6, 0.8], height: 0.075}
  planner: {dt: 0.005, com_height: 0.81, omega_mode: time_varying, zmp: {ds_end: 0.0, ss_end: 0.0}}
  mpc: {horizon: 100, variant: unconstrained}
  walking: {replan: every_tick}
  dcm: {k_xi: 2.0, k_Xi: 0.3}
  sim: {cone: elliptic, impratio: 10.0}
  video: {enabled: false}
  sensing: {q_std: 0.0, v_std: 0.0, accel_std: 50.0, filter: true, seed: 0}
sweep:
  grid:
    mpc.variant: [unconstrained, zmp_polygon]
  zip:  # encoder noise (position [rad], velocity [rad/s]), with and without the filter
    sensing.q_std: [0.0005, 0.0005, 0.001, 0.001, 0.002, 0.002]
    sensing.v_std: [0.02, 0.02, 0.05, 0.05, 0.1, 0.1]
    sensing.filter: [true, false, true, false, true, false]
summary:
  columns: [completed, fell, fall_time, fall_reason, footholds_reached, dcm_error_m.horizontal_rms,
            dcm_error_m.horizontal_max, landing_error_m.max, stance_slip_m.max, qp_failures, fallbacks]
  plots:
    - {type: map, x: [sensing.q_std, sensing.v_std, sensing.filter], y: mpc.variant, value: completed,
       title: "cinder blocks with encoder noise: walk completed", xlabel: "q_std [rad], v_std [rad/s], filter",
       ylabel: "MPC"}
    - {type: map, x: [sensing.q_std, sensing.v_std, sensing.filter], y: mpc.variant,
       value: dcm_error_m.horizontal_rms, title: "cinder blocks with encoder noise: DCM error RMS [m]",
       xlabel: "q_std [rad], v_std [rad/s], filter", ylabel: "MPC"}
