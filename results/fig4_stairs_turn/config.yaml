# Paper Fig. 2, 4 and 5: 4 forward steps up blocks of 0.07, 0.14, 0.21, 0.28 m while turning,
# 1 s steps (0.33 s double / 0.67 s single support), CoM 0.85 m above the stance foot, dt = 5 ms.
# Regenerates results/fig4_stairs_turn/ with: tvdcm run configs/fig4_stairs_turn.yaml
name: fig4_stairs_turn
kind: plan
footsteps:
  sole: {heel: 0.10, toe: 0.12, width: 0.13}
  generator:
    type: cinder_blocks
    heights: [0.07, 0.14, 0.21, 0.28]
    stride: 0.28
    step_width: 0.2
    turn_radius: 1.5
    ds_duration: 0.33
    ss_duration: 0.67
    first_side: right
  final_ds_duration: 0.33
  final_hold: 1.0
planner:
  dt: 0.005
  com_height: 0.85
  mass: 90.0
  omega_mode: time_varying
  zmp: {ds_end: 0.0, ss_end: 0.05}
