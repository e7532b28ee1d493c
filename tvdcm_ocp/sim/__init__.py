"""Layer 4: MuJoCo simulation, the closed loop with pushes, fall detection, rendering."""

from tvdcm_ocp.sim.fall import FallDetector
from tvdcm_ocp.sim.loop import LoopResult, Push, run_closed_loop
from tvdcm_ocp.sim.mujoco_sim import Simulator

__all__ = ["FallDetector", "LoopResult", "Push", "Simulator", "run_closed_loop"]
