"""Torque budget of standing on one leg: the least share of its torque limits a robot needs to hold
its CoM a height H above one sole, the trunk pitched forward by a given lean, as a function of H.

Statics of the full Pinocchio model of a shipped robot (every link's mass, the other leg and the
arms in the reference posture): the sole carries the whole weight, and the stance leg's joints
(the chain from the base to the sole frame) are chosen (SLSQP) to minimise the largest
|tau_j| / tau_max_j over that leg, with the base level in roll and pitched forward by the lean,
the sole flat and facing the base's heading, the CoM H above the sole, over its centre line and
over the sole rectangle (the CoP of a static stance). The answer is a lower bound for a
quasi-static single support at that CoM height: a controller holding the trunk at that lean pays
at least this (a moving CoM can need more: see configs/robots/README.md). Why Romeo cannot step
onto the Fig. 6 blocks as planned: the CoM plan is constant through the double support, so the
single support on a block starts with the CoM (com_height - rise) above the higher sole.

Prints one line per (lean, height); ``--json PATH`` also writes them (atomically):
  PYTHONPATH=. python scripts/torque_budget.py --robot romeo
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
from scipy.optimize import minimize

from tvdcm_ocp._atomic import atomic_write
from tvdcm_ocp.robot.model import Robot, load_robot
from tvdcm_ocp.robot.named import named_robot


class SingleStance:
    """One robot standing on its ``side`` sole (0 left, 1 right): configurations and their statics."""

    def __init__(self, robot: Robot, side: int = 1):
        self.robot, self.model = robot, robot.model
        self.data = self.model.createData()
        self.sole = self.model.getFrameId(robot.foot_frames[side])
        chain = [j for j in self.model.supports[self.model.frames[self.sole].parentJoint] if j >= 2]
        self.leg = np.array([self.model.joints[j].idx_v - 6 for j in chain])  # actuated indices of the stance leg
        self.q0 = robot.q_standing.copy()

    def configuration(self, x: np.ndarray) -> np.ndarray:
        """x = (stance leg joint angles, base roll, base pitch) -> q with the base at the origin, facing +x."""
        q = self.q0.copy()
        q[7 + self.leg] = x[:len(self.leg)]
        q[:3] = 0.0
        q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(x[-2], x[-1], 0.0)).coeffs()
        return q

    def statics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, pin.SE3]:
        """(CoM in the sole frame (3,), joint torques (nu,) [N m], sole wrench in the sole frame (6,), sole pose):
        the torques and the wrench that hold the robot still on that sole alone (g(q) = J^T f + [0, tau])."""
        m, d = self.model, self.data
        pin.framesForwardKinematics(m, d, q)
        sole = d.oMf[self.sole].copy()
        com = sole.actInv(pin.centerOfMass(m, d, q))
        g = pin.computeGeneralizedGravity(m, d, q)
        J = pin.computeFrameJacobian(m, d, q, self.sole, pin.LOCAL)
        f = np.linalg.solve(J[:, :6].T, g[:6])
        return com, g[6:] - J[:, 6:].T @ f, f, sole

    def least_ratio(self, height: float, lean: float) -> dict:
        """The stance that needs the least max |tau| / limit over the stance leg, CoM ``height`` above the
        sole, the sole flat and facing the base's heading, the base level in roll and pitched ``lean``
        [rad] forward (as the whole-body QP holds it); None if no start converges."""
        n, lim = len(self.leg), self.robot.effort_limit[self.leg]
        sole = self.robot.sole
        lo = self.model.lowerPositionLimit[7 + self.leg]
        hi = self.model.upperPositionLimit[7 + self.leg]

        def state(z):
            com, tau, _, pose = self.statics(self.configuration(np.append(z[:n + 1], lean)))
            return com, tau, pin.log3(pose.rotation)

        cons = [{"type": "eq", "fun": lambda z: state(z)[0][2] - height},
                {"type": "eq", "fun": lambda z: state(z)[0][1]},
                {"type": "eq", "fun": lambda z: state(z)[2]},
                {"type": "ineq", "fun": lambda z: z[-1] - np.abs(state(z)[1][self.leg]) / lim},
                {"type": "ineq", "fun": lambda z: np.array([state(z)[0][0] + sole.heel, sole.toe - state(z)[0][0]])}]
        bounds = list(zip(lo, hi)) + [(0.0, 0.0), (0.0, 10.0)]
        best = None
        for scale in (0.5, 1.0, 1.5):
            x0 = np.append(self.q0[7 + self.leg] * scale, [0.0, 2.0])
            res = minimize(lambda z: z[-1], np.clip(x0, [b[0] for b in bounds], [b[1] for b in bounds]),
                           constraints=cons, bounds=bounds, method="SLSQP", options={"maxiter": 400, "ftol": 1e-10})
            feasible = res.success and max(abs(state(res.x)[0][2] - height), abs(state(res.x)[0][1])) < 1e-6
            if feasible and (best is None or res.fun < best.fun):
                best = res
        if best is None:
            return None
        com, tau, _ = state(best.x)
        names = [self.robot.joint_names[i] for i in self.leg]
        worst = int(np.argmax(np.abs(tau[self.leg]) / lim))
        return {"height_m": height, "lean_rad": lean, "max_ratio": round(float(best.x[-1]), 4),
                "limiting_joint": names[worst], "com_x_m": round(float(com[0]), 4),
                "torque_Nm": {k: round(float(t), 2) for k, t in zip(names, tau[self.leg])},
                "limit_Nm": {k: round(float(v), 2) for k, v in zip(names, lim)},
                "posture_rad": {k: round(float(v), 7) for k, v in zip(names, best.x[:n])}}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--robot", default="romeo")
    p.add_argument("--heights", type=float, nargs="+", default=[0.58, 0.60, 0.62, 0.64, 0.66])
    p.add_argument("--leans", type=float, nargs="+", default=[0.0, 0.1, 0.2])
    p.add_argument("--json", type=Path, default=None, help="also write the stances to this JSON file")
    a = p.parse_args(argv)
    robot = load_robot(named_robot(a.robot))
    stance = SingleStance(robot)
    rows = []
    for lean in a.leans:
        for h in a.heights:
            row = stance.least_ratio(h, lean)
            rows.append(row or {"height_m": h, "lean_rad": lean, "max_ratio": None})
            if row:
                print(f"lean {lean:.2f} rad, CoM {h:.3f} m above the sole: {row['max_ratio']:.3f} of "
                      f"{row['limiting_joint']}'s limit (knee {row['torque_Nm'].get(_knee(row), math.nan)} N m)")
    if a.json is None:
        return 0
    text = json.dumps({"robot": a.robot, "mass_kg": round(robot.mass, 3),
                                       "standing_com_height_m": round(robot.geometry.com_height, 4),
                                       "command": f"PYTHONPATH=. python scripts/torque_budget.py --robot {a.robot}",
                                       "stances": rows}, indent=1) + "\n"
    atomic_write(a.json, lambda tmp: tmp.write_text(text))
    print(f"wrote {a.json}")
    return 0


def _knee(row: dict) -> str:
    return next((k for k in row["torque_Nm"] if "knee" in k.lower()), "")


if __name__ == "__main__":
    raise SystemExit(main())
