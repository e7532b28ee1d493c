# CentroidalControlCollection's shared scenario (github.com/isri-aist/CentroidalControlCollection,
# BSD-2; numbers read from its tests, nothing copied): every planner of planner.method in closed loop
# with a 2D point mass driven by the planned ZMP. Paths below are in that repository.
# Run: tvdcm run configs/ccc_scenario.yaml  -> results/ccc_scenario/ (metrics.json, ccc_scenario.png,
# Test<Method>.txt in CCC's columns: copy them to /tmp to overlay with tests/scripts/plotTestZmpBasedMethodResults.py)
name: ccc_scenario
kind: ccc
description: CCC's shared ZMP-planning scenario; preview control, linear MPC, constant-height and time-varying DCM
scenario:
  com_height: 1.0          # tests/src/TestDcmTracking.cpp: "double com_height = 1.0; // [m]" (same in TestPreviewControlZmp.cpp, TestLinearMpcZmp.cpp)
  sim_dt: 0.005            # TestDcmTracking.cpp: "double sim_dt = 0.005; // [sec]"
  end_time: 10.0           # TestDcmTracking.cpp: "constexpr double end_time = 10.0; // [sec]"
  transit_duration: 0.2    # TestDcmTracking.cpp: "double transit_duration = 0.2; // [sec]"
  swing_duration: 0.8      # TestDcmTracking.cpp: "double swing_duration = 0.8; // [sec]"
  initial_feet:            # tests/src/FootstepManager.h: FootstepManager's default initial_footstance
    left: [0.0, 0.1]
    right: [0.0, -0.1]
  footsteps:               # TestDcmTracking.cpp: the six appendFootstep(Footstep(foot, pos, transit_start_time, ...)) calls
    - {foot: left, position: [0.2, 0.1], start: 2.0}
    - {foot: right, position: [0.4, -0.1], start: 3.0}
    - {foot: left, position: [0.6, 0.1], start: 4.0}
    - {foot: right, position: [0.8, -0.1], start: 5.0}
    - {foot: left, position: [0.6, 0.1], start: 6.0}
    - {foot: right, position: [0.6, -0.1], start: 7.0}
  foot_size: [0.1, 0.05]   # FootstepManager.h: "foot_size_ = Eigen::Vector2d(0.1, 0.05)" (ZMP limits: support box +- half of it)
  disturbances:            # TestDcmTracking.cpp: "disturb_time_list = {4.5, 8.5}", "disturb_impulse_per_mass = (0.05, 0.05); // [m/s]"
    times: [4.5, 8.5]      # added to the CoM velocity after the tick that reaches each time (the loop of the test)
    impulse_per_mass: [0.05, 0.05]  # SimModels.h addDisturb adds impulse.x() to both axes: the same here, both are 0.05
checks:                    # TestDcmTracking.cpp / TestPreviewControlZmp.cpp EXPECT_LT bounds
  zmp_error_every_tick: 0.1  # "EXPECT_LT((planned_zmp - ref_zmp).norm(), 0.1); // [m]" every tick
  final_error: 0.01          # "EXPECT_LT(... .norm(), 1e-2)" for the final planned ZMP, CoM and CoM velocity
methods:
  preview:                 # tests/src/TestPreviewControlZmp.cpp: horizon_duration = 2.0 s (we preview at sim_dt, CCC at horizon_dt 0.01 s)
    preview_time: 2.0
    zmp_weight: 1.0        # include/CCC/PreviewControlZmp.h: WeightParam(_zmp = 1.0, _com_jerk = 1e-8)
    jerk_weight: 1.0e-6    # Kajita et al. 2003's R: with CCC's 1e-8 our law at the 5 ms tick diverged after the first push (measured)
  lmpc:                    # tests/src/TestLinearMpcZmp.cpp: horizon_duration = 2.0 s, horizon_dt = 0.02 s
    horizon_time: 2.0
    period: 0.02
    zmp_weight: 1.0        # ours: tracks the reference ZMP (CCC's LinearMpcZmp minimises the jerk only, zmp_weight 0)
    jerk_weight: 1.0e-6
    terminal_dcm_weight: 1000.0  # ours: the DCM at the horizon's end on the reference (without it the loop diverged at 1.2 s horizons)
    margin: 0.0            # CCC's boxes as they are (src/LinearMpcZmp.cpp clamps the ZMP into them; we do not clamp)
  constant_dcm:            # include/CCC/DcmTracking.h: DcmTracking(com_height, feedback_gain = 2.0)
    feedback_gain: 2.0
  tvdcm:
    feedback_gain: 2.0
