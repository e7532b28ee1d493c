# Model error on the paper's cinder-block course (Fig. 6): the simulated Talos is 15 % or 10 % lighter
# or heavier (every body alike), or carries 9 kg more on its torso (a backpack 0.1 m behind it) or 9 kg
# less (a part the URDF has and the robot lacks), or its CoM sits 2 cm off (forward, backward,
# sideways), or the floor's friction is 0.4 to 1.0, while the controller keeps its model (90.27 kg,
# nominal CoM, friction 0.8). Each walked as the model is (estimation.calibrate: false) and after a
# 1.5 s still stand whose contact forces measure the mass and the horizontal CoM that the controller
# then walks with (true), for the unconstrained and the ZMP-constrained MPC, every tick:
# 2 x 2 x 14 = 56 walks.
# Regenerates results/walk_model_error/ with: tvdcm run configs/walk_model_error.yaml
name: walk_model_error
kind: sweep
description: "model error, cinder blocks"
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
  estimation: {calibrate: false, stand_time: 1.5, window: 0.75}
sweep:
  grid:
    mpc.variant: [unconstrained, zmp_polygon]
    estimation.calibrate: [false, true]
  zip:
    model_error.mass_scale: [1.0, 0.85, 0.9, 1.1, 1.15, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    model_error.payload.mass: [0, 0, 0, 0, 0, 9.0, -9.0, 0, 0, 0, 0, 0, 0, 0]
    model_error.payload.position: [[0, 0, 0.164], [0, 0, 0.164], [0, 0, 0.164], [0, 0, 0.164], [0, 0, 0.164],
                                   [-0.1, 0, 0.1], [0, 0, 0.164], [0, 0, 0.164], [0, 0, 0.164], [0, 0, 0.164],
                                   [0, 0, 0.164], [0, 0, 0.164], [0, 0, 0.164], [0, 0, 0.164]]
    model_error.com_offset: [[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0],
                             [0.02, 0, 0], [-0.02, 0, 0], [0, 0.02, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]
    model_error.friction: [null, null, null, null, null, null, null, null, null, null, 0.4, 0.5, 0.6, 1.0]
summary:
  columns: [completed, fell, fall_time, fall_reason, footholds_reached, estimation.mass_kg, estimation.true_mass_kg,
            estimation.com_offset_m, dcm_error_m.horizontal_rms,
            dcm_error_m.horizontal_max, landing_error_m.max, stance_slip_m.max, qp_failures, fallbacks]
  plots:
    - {type: map, x: [model_error.mass_scale, model_error.payload.mass, model_error.com_offset, model_error.friction],
       y: [estimation.calibrate, mpc.variant], value: completed, title: "cinder blocks with model error: walk completed",
       xlabel: "mass scale, torso payload [kg], CoM offset [m], friction (null: nominal 0.8)",
       ylabel: "stand calibration, MPC"}
    - {type: map, x: [model_error.mass_scale, model_error.payload.mass, model_error.com_offset, model_error.friction],
       y: [estimation.calibrate, mpc.variant], value: dcm_error_m.horizontal_rms,
       title: "cinder blocks with model error: DCM error RMS [m]",
       xlabel: "mass scale, torso payload [kg], CoM offset [m], friction (null: nominal 0.8)",
       ylabel: "stand calibration, MPC"}
