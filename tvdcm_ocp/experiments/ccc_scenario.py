"""CentroidalControlCollection's shared test scenario (isri-aist/CentroidalControlCollection,
tests/src/TestDcmTracking.cpp and its siblings, FootstepManager.h, SimModels.h; BSD-2, re-written
here from its description): a 2D point mass on flat ground at a constant CoM height, driven by the
planned ZMP, stepping six times.

Reference ZMP (FootstepManager::update, refZmp): knots joined linearly. A footstep of foot f to
position p starting its transfer at T moves the ZMP from the middle of the stance to the other foot
over [T, T + d/2] (d: transfer duration), keeps it there during the swing [T + d/2, T + d/2 + s]
(s: swing duration) and moves it to the new middle over [T + d/2 + s, T + d + s]. The ZMP limits
(zmpLimits) are the box spanned by the feet in contact, widened by half the foot size.
Point mass (ComZmpSim2d): x'' = (g / z) (x - p) per axis, p held over each tick (exact zero-order hold).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.dynamics.symbolic import GRAVITY
from tvdcm_ocp.errors import ConfigError
from tvdcm_ocp.experiments.schema import Section


@dataclass(frozen=True)
class CccStep:
    """foot: "left" | "right"; position (2,) [m]; start: the start of its ZMP transfer [s]."""

    foot: str
    position: tuple[float, float]
    start: float


@dataclass(frozen=True)
class CccScenario:
    """The scenario of the module docstring (every number from the config, which cites its source)."""

    com_height: float
    sim_dt: float
    end_time: float
    transit_duration: float
    swing_duration: float
    initial_left: tuple[float, float]
    initial_right: tuple[float, float]
    steps: tuple[CccStep, ...]
    foot_size: tuple[float, float]
    disturbance_times: tuple[float, ...]
    impulse_per_mass: tuple[float, float]

    @property
    def omega(self) -> float:
        return math.sqrt(GRAVITY / self.com_height)

    def knots(self) -> tuple[np.ndarray, np.ndarray, list[tuple[float, dict]]]:
        """(times (K,), ZMP knots (K, 2), [(time, feet in contact {foot: (2,)})]) of the whole walk."""
        feet = {"left": np.array(self.initial_left), "right": np.array(self.initial_right)}
        mid = lambda f: 0.5 * (f["left"] + f["right"])  # noqa: E731
        times, zmps, stances = [0.0], [mid(feet)], [(0.0, dict(feet))]
        half, swing = 0.5 * self.transit_duration, self.swing_duration
        for s in self.steps:
            other = "right" if s.foot == "left" else "left"
            times += [s.start, s.start + half, s.start + half + swing]
            zmps += [mid(feet), feet[other].copy(), feet[other].copy()]
            stances.append((s.start + half, {other: feet[other].copy()}))
            feet[s.foot] = np.array(s.position)
            stances.append((s.start + half + swing, dict(feet)))
            times.append(s.start + self.transit_duration + swing)
            zmps.append(mid(feet))
        return np.array(times), np.array(zmps), stances

    def reference_zmp(self, t: np.ndarray) -> np.ndarray:
        """The reference ZMP (K, 2) [m] at times t (K,), held after the last knot."""
        times, zmps, _ = self.knots()
        t = np.asarray(t, dtype=float)
        return np.stack([np.interp(t, times, zmps[:, a]) for a in range(2)], axis=1)

    def zmp_limits(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lower (K, 2), upper (K, 2)) of the ZMP box at times t [m]; a knot's stance holds from it on."""
        _, _, stances = self.knots()
        starts = np.array([s for s, _ in stances])
        which = np.searchsorted(starts, np.asarray(t, dtype=float) + 1e-9, side="right") - 1
        half = 0.5 * np.array(self.foot_size)
        boxes = [(np.min(list(f.values()), axis=0) - half, np.max(list(f.values()), axis=0) + half) for _, f in stances]
        return np.array([boxes[i][0] for i in which]), np.array([boxes[i][1] for i in which])

    def final_zmp(self) -> np.ndarray:
        return self.knots()[1][-1]


class PointMass:
    """x'' = omega^2 (x - p) per horizontal axis, p held over dt: the exact solution (cosh, sinh)."""

    def __init__(self, omega: float, dt: float):
        self.omega, self.dt = omega, dt
        self.c, self.s = math.cosh(omega * dt), math.sinh(omega * dt)
        self.position = np.zeros(2)
        self.velocity = np.zeros(2)

    def step(self, zmp: np.ndarray) -> None:
        e = self.position - zmp
        self.position, self.velocity = (zmp + e * self.c + self.velocity * self.s / self.omega,
                                        e * self.omega * self.s + self.velocity * self.c)


def _pair(sec: Section, key: str) -> tuple[float, float]:
    x, y = sec.vector(key, 2)
    return (x, y)


def scenario_from_config(sec: Section) -> CccScenario:
    """The ``scenario:`` section (see configs/ccc_scenario.yaml)."""
    com_height = sec.number("com_height", positive=True, maximum=10.0)
    sim_dt = sec.number("sim_dt", positive=True, minimum=1e-4, maximum=0.05)
    end_time = sec.number("end_time", positive=True, maximum=600.0)
    transit = sec.number("transit_duration", positive=True, maximum=10.0)
    swing = sec.number("swing_duration", positive=True, maximum=10.0)
    feet = sec.section("initial_feet", required=True)
    left, right = _pair(feet, "left"), _pair(feet, "right")
    feet.done()
    steps = []
    for st in sec.sections("footsteps"):
        steps.append(CccStep(st.string("foot", choices=("left", "right")), _pair(st, "position"),
                             st.number("start", nonnegative=True)))
        st.done()
    for i, (a, b) in enumerate(zip(steps, steps[1:])):
        if b.start < a.start + transit + swing - 1e-12:
            raise ConfigError(f"{sec.path}.footsteps[{i + 1}].start", f"{b.start:g} s starts before footstep {i} "
                                                                      f"ends ({a.start + transit + swing:g} s)")
    size = _pair(sec, "foot_size")
    dist = sec.section("disturbances")
    times = dist.vector("times", None, ())
    impulse = _pair(dist, "impulse_per_mass") if dist.has("impulse_per_mass") else (0.0, 0.0)
    dist.done()
    sec.done()
    return CccScenario(com_height, sim_dt, end_time, transit, swing, left, right, tuple(steps), size,
                       tuple(times), impulse)
