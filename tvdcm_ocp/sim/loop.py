"""The closed loop: MuJoCo physics, DCM control and the whole-body QP, with pushes and fall detection.

Physics runs at 1 / timestep; the controller runs every ``control_decimation`` physics steps and its
torques are held in between (zero-order hold).  Everything is logged per control tick as arrays,
wall times [s] included: ``time_tick`` the whole tick (MuJoCo's state read to the torques written
into it), ``time_state`` the state read (and sensing), ``time_terms`` Pinocchio, ``time_reference``
the contact forces, the reference and the DCM law, ``time_build`` and ``time_qp`` the whole-body QP.

The outcome of a run is one of :data:`OUTCOMES`: ``ok`` (ran to the end with a working controller),
``fell`` (:class:`~tvdcm_ocp.sim.fall.FallDetector`), ``controller_failed`` (the whole-body QP fell
back longer or more often than the detector allows), ``simulation_unstable`` (MuJoCo flagged the
state, e.g. reset it after a bad acceleration) or ``simulation_failed`` (non-finite state). The run
stops at the first of these events; the log ends at the last control tick before it.
"""

from __future__ import annotations

import contextlib
import math
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from tvdcm_ocp.control.reference import ControlTarget, Measurement
from tvdcm_ocp.control.dcm_controller import DcmController
from tvdcm_ocp.control.wbc.controller import WbcCommand, WholeBodyController
from tvdcm_ocp.errors import ConfigError, SimulationError, SimulationUnstable
from tvdcm_ocp.sim.fall import FallDetector
from tvdcm_ocp.sim.mujoco_sim import Simulator

OUTCOMES = ("ok", "fell", "controller_failed", "simulation_unstable", "simulation_failed")
MAX_TICKS = 300_000  # control ticks of one run (600 s at 500 Hz); the per-tick log is about 1 kB
# BLAS threads inside the loop: its matrices are tiny, and a second BLAS thread only competes with
# MuJoCo and other processes for the cores (None: leave the library's setting alone)
BLAS_THREADS: int | None = 1


@contextlib.contextmanager
def blas_threads(n: int | None):
    """Limit the BLAS libraries loaded in this process to n threads inside the block (threadpoolctl
    if installed, else OpenBLAS's own setter found by ctypes); restored on exit. None: no change."""
    if n is None:
        yield
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        threadpool_limits = None
    if threadpool_limits is not None:
        with threadpool_limits(limits=n, user_api="blas"):
            yield
        return
    handles = _openblas_setters()
    before = [get() for _, get in handles]
    for set_, _ in handles:
        set_(n)
    try:
        yield
    finally:
        for (set_, _), k in zip(handles, before):
            set_(k)


def blas_thread_counts() -> list[int]:
    """Threads of each OpenBLAS loaded in this process (ctypes; empty if none is found)."""
    return [get() for _, get in _openblas_setters()]


def _openblas_setters() -> list:
    """(set_num_threads, get_num_threads) of each OpenBLAS library mapped into this process."""
    import ctypes

    try:
        with open("/proc/self/maps") as maps:
            paths = sorted({line.split()[-1] for line in maps if "openblas" in line.lower() and "/" in line})
    except OSError:
        return []
    found = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for prefix, suffix in (("openblas", ""), ("scipy_openblas", "64_"), ("openblas", "64_")):
            setter, getter = f"{prefix}_set_num_threads{suffix}", f"{prefix}_get_num_threads{suffix}"
            if hasattr(lib, setter) and hasattr(lib, getter):
                found.append((getattr(lib, setter), getattr(lib, getter)))
                break
    return found


@dataclass(frozen=True)
class Push:
    """A base velocity change delta_velocity (3,) [m/s] (world frame) applied at ``time`` [s]."""

    time: float
    delta_velocity: tuple[float, float, float]

    def __post_init__(self):
        if not math.isfinite(self.time) or self.time < 0:
            raise ConfigError("push.time", f"must be a non-negative time, got {self.time}")
        if len(self.delta_velocity) != 3 or not all(math.isfinite(v) for v in self.delta_velocity):
            raise ConfigError("push.delta_velocity", "must be 3 finite numbers [m/s]")


@dataclass(frozen=True)
class LoopResult:
    """Per-tick logs (dict of arrays, first axis = control ticks) and the outcome."""

    log: dict
    fell: bool
    fall_time: float | None
    fall_reason: str | None
    wall_time: float
    physics_time: float
    sim_time: float
    n_fallbacks: int
    fallback_statuses: dict = field(default_factory=dict)
    outcome: str = "ok"  # one of OUTCOMES
    outcome_reason: str | None = None  # why, when not "ok"
    outcome_time: float | None = None  # when [s], when not "ok"
    longest_fallback_ticks: int = 0  # the longest run of consecutive fallback ticks
    cpu_time: float = 0.0  # CPU time of this process during the run [s] (wall_time minus waiting for a core)

    @property
    def survived(self) -> bool:
        """Ran to the end, upright, with a working controller and a sound simulation."""
        return self.outcome == "ok"


def run_closed_loop(sim: Simulator, wbc: WholeBodyController, dcm: DcmController,
                    target: Callable[[float, Measurement], ControlTarget], duration: float,
                    control_decimation: int = 2, pushes: tuple[Push, ...] = (),
                    fall: FallDetector | None = None, progress: Callable[[str], None] | None = None,
                    frame_callback: Callable[[float], None] | None = None,
                    sensing: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None,
                    compensation: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] | None = None
                    ) -> LoopResult:
    """Simulate for ``duration`` [s]; stop early on a fall. Returns the logs and outcome.
    ``sensing(q, v) -> (q, v)``: what the controller sees of the state (noise, filter); None: exact.
    ``compensation(momentum_rate, sole_forces, com_velocity) -> momentum_rate``: what the QP is asked
    instead of the DCM law's momentum rate (an observer's correction; ``lmom_rate_cmd`` logs the law's);
    None: the law's.

    BLAS runs on :data:`BLAS_THREADS` threads meanwhile. ``time_tick`` is the whole control tick,
    from reading MuJoCo's state to writing the torques into it."""
    with blas_threads(BLAS_THREADS):
        return _run(sim, wbc, dcm, target, duration, control_decimation, pushes, fall, progress, frame_callback,
                    sensing, compensation or _as_commanded)


def _as_commanded(momentum_rate: np.ndarray, sole_forces: np.ndarray, com_velocity: np.ndarray) -> np.ndarray:
    return momentum_rate


def _run(sim, wbc, dcm, target, duration, control_decimation, pushes, fall, progress, frame_callback,
         sensing, compensate) -> LoopResult:
    if control_decimation < 1:
        raise ConfigError("control.decimation", f"must be >= 1, got {control_decimation}")
    fall = fall or FallDetector()
    dt_ctrl = sim.dt * control_decimation
    n_ticks = int(round(duration / dt_ctrl)) if math.isfinite(duration) else 0
    if not 1 <= n_ticks <= MAX_TICKS:
        raise ConfigError("duration", f"{duration:g} s gives {n_ticks} control ticks of {dt_ctrl:g} s; "
                                      f"between 1 and {MAX_TICKS}")
    nu = wbc.robot.nu
    L = {k: np.full((n_ticks,) + s, np.nan) for k, s in {
        "t": (), "com": (3,), "com_vel": (3,), "dcm": (3,), "dcm_ref": (3,), "vrp_cmd": (3,),
        "lmom_rate_cmd": (3,), "force_cmd": (2, 3), "force_meas": (2, 3), "tau": (nu,), "qp_success": (),
        "fallback": (), "time_terms": (), "time_build": (), "time_qp": (), "time_tick": (), "time_state": (),
        "time_reference": (),
        "base_pos": (3,), "foot_pos": (2, 3), "foot_yaw": (2,), "cop_meas": (2,),
        "angular_momentum": (3,)}.items()}
    pending = sorted(pushes, key=lambda p: p.time)
    statuses: dict[str, int] = {}
    flight = 0.0
    fell_reason, fall_time = None, None
    outcome, reason, when = "ok", None, None
    fallback_run = longest_run = 0
    sim_time = 0.0
    sim.physics_time = 0.0
    wall_start = time.perf_counter()
    cpu_start = time.process_time()
    t0 = sim.time
    n_done = 0
    last_vrp = np.full(3, np.nan)
    for k in range(n_ticks):
        t = sim.time - t0
        try:
            while pending and pending[0].time <= t + 1e-12:
                sim.push(pending.pop(0).delta_velocity)
        except SimulationError as exc:
            outcome, reason, when = _simulation_outcome(exc, t0, t)
            break
        tick_start = time.perf_counter()
        q, v = sim.state()
        if sensing is not None:
            q, v = sensing(q, v)
        t_state = time.perf_counter()
        wbc.update(q, v)
        t_terms = time.perf_counter()
        terms = wbc.terms
        com = wbc.com if wbc.state_is_finite else np.full(3, np.nan)
        com_vel = wbc.com_velocity if wbc.state_is_finite else np.full(3, np.nan)
        forces, cop = sim.sole_contacts()
        R = terms.foot_R.tolist()  # (2, 3, 3): the soles' rotations
        sole_yaws = np.array([math.atan2(R[0][1][0], R[0][0][0]), math.atan2(R[1][1][0], R[1][0][0])])
        sole_pos = terms.foot_p.copy()
        ref = target(t, Measurement(com, com_vel, sole_pos, sole_yaws, forces, last_vrp))
        cmd = dcm.step(com, com_vel, ref.dcm, dt_ctrl)
        t_reference = time.perf_counter()
        out = wbc.solve(WbcCommand(compensate(cmd.momentum_rate, forces, com_vel), ref.stance, ref.foot_targets, ref.pelvis_rotation,
                                   ref.torso_rotation, normal_force_limit=ref.normal_force_limit))
        try:
            sim.set_torques(out.tau)
            torque_error = None
        except SimulationError as exc:  # raised where the physics would have run
            torque_error = exc
        tick = time.perf_counter() - tick_start
        last_vrp = cmd.vrp
        for key, value in ref.info.items():
            if f"ref_{key}" not in L:
                L[f"ref_{key}"] = np.full((n_ticks,) + np.shape(value), np.nan)
            L[f"ref_{key}"][k] = value
        if out.fallback:
            statuses[out.status] = statuses.get(out.status, 0) + 1
        L["t"][k] = t
        L["com"][k], L["com_vel"][k], L["dcm"][k] = com, com_vel, cmd.dcm
        L["dcm_ref"][k], L["vrp_cmd"][k], L["lmom_rate_cmd"][k] = ref.dcm.dcm, cmd.vrp, cmd.momentum_rate
        L["force_cmd"][k] = out.forces.sum(axis=1)
        L["force_meas"][k] = forces
        L["tau"][k] = out.tau
        L["qp_success"][k], L["fallback"][k] = out.success, out.fallback
        L["time_terms"][k], L["time_build"][k], L["time_qp"][k] = out.time_terms, out.time_build, out.time_qp
        L["time_tick"][k] = tick
        L["time_state"][k], L["time_reference"][k] = t_state - tick_start, t_reference - t_terms
        L["base_pos"][k] = q[:3]
        L["foot_pos"][k] = sole_pos
        L["foot_yaw"][k] = sole_yaws
        L["cop_meas"][k] = cop
        L["angular_momentum"][k] = terms.hg[3:6]
        n_done = k + 1
        fallback_run = fallback_run + 1 if out.fallback else 0
        longest_run = max(longest_run, fallback_run)
        if fallback_run * dt_ctrl > fall.max_fallback_time + 1e-9:
            outcome, when = "controller_failed", t
            reason = (f"the whole-body QP fell back on {fallback_run} ticks in a row ({fallback_run * dt_ctrl:.3f} s > "
                      f"fall.max_fallback_time = {fall.max_fallback_time:g} s), last status: {out.status}")
            break
        try:
            if torque_error is not None:
                raise torque_error
            sim.advance(control_decimation)
        except SimulationError as exc:
            outcome, reason, when = _simulation_outcome(exc, t0, t + dt_ctrl)
            break
        sim_time = sim.time - t0
        in_contact = np.any(L["force_meas"][k][:, 2] > 1.0)
        flight = 0.0 if in_contact else flight + dt_ctrl
        # base height above the lower sole: the stance surface, on flat ground or on a block
        sole_z = float(L["foot_pos"][k][:, 2].min())
        base_R = sim.data.xmat[1].reshape(3, 3)
        fall_why = fall.check(float(sim.data.qpos[2]) - sole_z, base_R, flight)
        if frame_callback is not None:
            frame_callback(sim.time - t0)
        if fall_why is not None:
            fell_reason, fall_time = fall_why, sim.time - t0
            outcome, when = "fell", fall_time
            reason = f"fell: {fell_reason}"
            break
        if progress is not None and (k + 1) % max(1, n_ticks // 10) == 0:
            progress(f"t = {sim.time - t0:5.2f} s / {duration:.2f} s")
    log = {key: arr[:n_done] for key, arr in L.items()}
    n_fallback_ticks = int(np.sum(log["fallback"] > 0.5))
    if outcome == "ok" and n_fallback_ticks > fall.max_fallback_share * n_done:
        outcome, when = "controller_failed", sim_time
        reason = (f"the whole-body QP fell back on {n_fallback_ticks} of {n_done} ticks "
                  f"({100 * n_fallback_ticks / n_done:.1f} % > fall.max_fallback_share = "
                  f"{100 * fall.max_fallback_share:g} %)")
    if outcome in ("simulation_unstable", "simulation_failed"):
        sim_time = when
    return LoopResult(log, fell_reason is not None, fall_time, fell_reason, time.perf_counter() - wall_start,
                      sim.physics_time, sim_time, wbc.n_fallbacks, statuses, outcome, reason, when, longest_run,
                      time.process_time() - cpu_start)


def _simulation_outcome(exc: SimulationError, t0: float, t_next: float) -> tuple[str, str, float]:
    """(outcome, reason, time) of a simulation that cannot go on; MuJoCo's own clock may have been reset."""
    if isinstance(exc, SimulationUnstable):
        return "simulation_unstable", str(exc), exc.time - t0
    return "simulation_failed", str(exc), t_next
