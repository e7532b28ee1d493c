# Talos stands still for 10 s on flat ground under the time-varying DCM law and the whole-body QP.
name: stand
kind: balance
scenario: stand
duration: 10.0
terrain:
  friction: 0.8
sim:
  timestep: 0.001          # physics 1 kHz
  control_decimation: 2    # control 500 Hz
wbc:
  backend: daqp            # qpoases | daqp | proxqp | osqp
dcm:
  k_xi: 2.0
  k_Xi: 0.3
