"""The touch-down prediction of every single-support tick: where the DCM will be when the swing foot
lands, against the plan, for the nominal touch-down and for every candidate step time.

The measured error grows by Phi = exp(int s dt) of eq. 10 (:class:`~tvdcm_ocp.planning.capture.RateIntegral`)
and the stance foot's CoP takes off what it can (:class:`~tvdcm_ocp.planning.capture.CopAuthority`):
e(T) = Phi e - (Phi - 1) dr (:func:`~tvdcm_ocp.planning.capture.capture_offset_xy`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from tvdcm_ocp.control.walking.params import StepAdjustmentParams
from tvdcm_ocp.planning.capture import CopAuthority, RateIntegral, capture_offset_xy, constant_omega_transition
from tvdcm_ocp.references.footsteps import FootPose, SoleGeometry


@dataclass(frozen=True)
class TouchdownQuery:
    """What the prediction reads on one tick, in the plan's clock.

    tau: plan time now [s]; ds: the step's double support (the lift-off's plan time) [s]; ss_now:
    the single support as currently planned [s]; elapsed: time into it [s]; nominal_ss: the walk's
    nominal single support [s]; omega: omega now [1/s]; com, com_velocity: measured (x, y) [m],
    [m/s]; stance: the stance foot."""

    tau: float
    ds: float
    ss_now: float
    elapsed: float
    nominal_ss: float
    omega: float
    com: tuple[float, float]
    com_velocity: tuple[float, float]
    stance: FootPose


class Candidate(NamedTuple):
    """A step time: single-support duration [s], the DCM offset from the plan's nominal touch-down
    that the footholds must absorb (2,) [m], its time cost, and the DCM predicted then (2,) [m]."""

    duration: float
    offset: tuple[float, float]
    time_cost: float
    dcm: tuple[float, float]


class Prediction(NamedTuple):
    """error: measured DCM (eq. 6) minus the plan's now (2,) [m]; now: the offset at the nominal
    touch-down with the time-varying DCM; constant_omega: the same by the constant-omega capture
    point; candidates: one per step time (:func:`time_budget`)."""

    error: tuple[float, float]
    now: tuple[float, float]
    constant_omega: tuple[float, float]
    candidates: list[Candidate]


def _at(a: np.ndarray, t: float, dt: float) -> tuple[float, float]:
    """(x, y) of the samples ``a`` (n, 3) at time t [s], linear on their uniform grid dt [s]."""
    i = min(max(int(t / dt), 0), len(a) - 2)
    w = min(max(t / dt - i, 0.0), 1.0)
    x0, y0, _, x1, y1, _ = a[i:i + 2].ravel().tolist()
    return (1.0 - w) * x0 + w * x1, (1.0 - w) * y0 + w * y1


def predict_touchdown(rk2: np.ndarray, vrp: np.ndarray, dt: float, rate: RateIntegral, query: TouchdownQuery,
                      sole: SoleGeometry, params: StepAdjustmentParams) -> Prediction:
    """The prediction of ``query`` against the plan's reverse-time DCM ``rk2`` and VRP ``vrp``
    (n, 3) [m] on its uniform grid ``dt`` [s], ``rate`` its :class:`RateIntegral`; the stance
    sole's CoP used up to ``params.cop_share`` of the way to its edges."""
    q, p = query, params
    touchdown = q.ds + q.ss_now
    xi = (q.com[0] + q.com_velocity[0] / q.omega, q.com[1] + q.com_velocity[1] / q.omega)  # eq. 6
    here, nominal_dcm = _at(rk2, q.tau, dt), _at(rk2, touchdown, dt)
    error = (xi[0] - here[0], xi[1] - here[1])
    zmp = _at(vrp, q.tau, dt)  # the reference ZMP (no moments): the blend's moves off the foot
    cop = CopAuthority.on_sole(zmp, (q.stance.x, q.stance.y), q.stance.yaw, sole.heel, sole.toe, sole.width,
                               p.cop_share)
    now = capture_offset_xy(*error, rate.transition(q.tau, touchdown), cop)
    const = capture_offset_xy(*error, constant_omega_transition(q.omega, q.tau, touchdown), cop)
    candidates = []
    durations = time_budget(p, q.elapsed, q.ss_now, q.nominal_ss)
    for d, phi in zip(durations, rate.transitions(q.tau, [q.ds + d for d in durations])):
        (px, py), (ox, oy) = _at(rk2, q.ds + d, dt), capture_offset_xy(error[0], error[1], phi, cop)
        dcm = (px + ox, py + oy)
        candidates.append(Candidate(d, (dcm[0] - nominal_dcm[0], dcm[1] - nominal_dcm[1]),
                                    p.time_weight * (q.nominal_ss - d) ** 2, dcm))
    return Prediction(error, now, const, candidates)


def time_budget(params: StepAdjustmentParams, elapsed: float, current: float, nominal: float) -> list[float]:
    """Candidate single-support durations [s], ``elapsed`` [s] into the swing: from the shortest
    admissible (min_swing, and min_remaining from now, or the ``current`` duration if that is
    sooner: a touch-down time once chosen stays available) to the ``nominal`` one."""
    shortest = max(params.min_swing, min(current, elapsed + params.min_remaining))
    if shortest >= nominal or params.timings == 1:
        return [nominal]
    k = params.timings - 1
    return [shortest + (nominal - shortest) * i / k for i in range(k)] + [nominal]
