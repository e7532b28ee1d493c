"""Smallest use of the API: plan four steps up cinder blocks and print where the DCM goes.

Run: python scripts/example_plan.py   (also run by the test suite)
"""

from tvdcm_ocp.planning import PlannerParams, plan_residuals, plan_walk
from tvdcm_ocp.references import cinder_blocks

footsteps = cinder_blocks([0.07, 0.14, 0.21, 0.28], stride=0.28, turn_radius=1.5, final_hold=1.0)
plan = plan_walk(footsteps, PlannerParams(dt=0.005, com_height=0.85, mass=90.0))

print(f"{plan.n} samples over {plan.t[-1]:.2f} s")
print(f"omega in [{plan.omega.min():.3f}, {plan.omega.max():.3f}] 1/s")
print(f"DCM from {plan.dcm[0].round(3)} to {plan.dcm[-1].round(3)} m")
print("largest residuals:", {k: f"{v:.1e}" for k, v in plan_residuals(plan).items()})
