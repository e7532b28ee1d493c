# Model error on the paper's cinder-block course (Fig. 6), corrected online: the simulated Talos is 15 %
# or 10 % lighter or heavier, or 9 kg heavier or lighter on its torso, while the controller keeps its model
# (90.27 kg) and observes, from the contact forces while it walks, the vertical force the model gets
# wrong (estimation.observer, eq. 3 of tvdcm_ocp/control/estimation/momentum_observer.py) and asks
# the whole-body QP that much less. No stand before the walk (configs/walk_model_error.yaml has the
# stand calibration and the uncorrected walks). Each for the unconstrained and the ZMP-constrained MPC,
# every tick: 2 x 7 = 14 walks.
# Regenerates results/walk_model_error_observer/ with: tvdcm run configs/walk_model_error_observer.yaml
name: walk_model_error_observer
kind: sweep
description: "model error, cinder blocks, vertical force observer"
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
  model_error:
    mass_scale: 1.0
    com_offset: [0.0, 0.0, 0.0]
    payload: {mass: 0.0, body: torso_2_link, position: [0.0, 0.0, 0.164]}
  estimation: {observer: true, observer_gain: 20.0}
sweep:
  grid:
    mpc.variant: [unconstrained, zmp_polygon]
  zip:
    model_error.mass_scale: [1.0, 0.85, 0.9, 1.1, 1.15, 1.0, 1.0]
    model_error.payload.mass: [0, 0, 0, 0, 0, 9.0, -9.0]
    model_error.payload.position: [[0, 0, 0.164], [0, 0, 0.164], [0, 0, 0.164], [0, 0, 0.164], [0, 0, 0.164],
                                   [-0.1, 0, 0.1], [0, 0, 0.164]]
summary:
  columns: [completed, fell, fall_time, fall_reason, footholds_reached, estimation.observer_mass_kg,
            estimation.true_mass_kg, estimation.observer_force_n, dcm_error_m.horizontal_rms,
            dcm_error_m.horizontal_max, landing_error_m.max, stance_slip_m.max, qp_failures, fallbacks]
  plots:
    - {type: map, x: [model_error.mass_scale, model_error.payload.mass], y: mpc.variant, value: completed,
       title: "cinder blocks with a mass error, observed online: walk completed",
       xlabel: "mass scale, torso payload [kg]", ylabel: "MPC"}
    - {type: map, x: [model_error.mass_scale, model_error.payload.mass], y: mpc.variant,
       value: dcm_error_m.horizontal_rms, title: "cinder blocks with a mass error, observed online: DCM error RMS [m]",
       xlabel: "mass scale, torso payload [kg]", ylabel: "MPC"}
