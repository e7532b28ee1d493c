# Fast step down: two 0.3 m steps down with 0.4 s single supports. The nominal quintic CoM height
# descends at 10.8 m/s^2 > g, so the reverse-time planner rejects it (omega^2 - omega_dot < 0).
# The omega NLP re-plans CoM height and omega within omega > rho, omega^2 - omega_dot > beta.
# Regenerates results/mpc_omega_nlp_step_down/ with: tvdcm run configs/mpc_omega_nlp_step_down.yaml
name: mpc_omega_nlp_step_down
kind: mpc_omega_nlp
footsteps:
  generator: {type: walk, n_steps: 2, stride: 0.25, heights: [-0.3, -0.3], ss_duration: 0.4}
planner: {dt: 0.005, com_height: 0.85, mass: 90.0}
bounds: {rho: 2.5, beta: 2.0, dz_min: 0.55, dz_max: 1.2}
nlp: {acceleration_weight: 1.0e-4, jerk_weight: 1.0e-3}
