"""Exception hierarchy: one root, specific subclasses that carry their data."""

from __future__ import annotations


class TvdcmError(Exception):
    """Root of every error raised on purpose by tvdcm_ocp."""


class ConfigError(TvdcmError, ValueError):
    """A configuration value violates a constraint.

    Attributes:
        field: dotted path of the offending field, e.g. ``footsteps.steps[3].z``.
        reason: what constraint was violated.
    """

    def __init__(self, field: str, reason: str):
        self.field = field
        self.reason = reason
        super().__init__(f"{field}: {reason}")


class InadmissiblePlanError(TvdcmError):
    """The references make the time-varying DCM uncontrollable (alpha^2 <= 0, omega <= rho, ...).

    Attributes:
        field: the input most likely responsible (e.g. ``footsteps.steps[2].z``).
        time: time of the first offending sample [s].
        reason: human-readable constraint.
    """

    def __init__(self, field: str, reason: str, time: float | None = None):
        self.field = field
        self.reason = reason
        self.time = time
        at = f" at t = {time:.3f} s" if time is not None else ""
        super().__init__(f"{field}: {reason}{at}")


class SolverError(TvdcmError):
    """A numerical solver failed.

    Attributes:
        solver: backend name.
        status: backend status string.
        problem: the problem object that failed (kept for debugging), or None.
    """

    def __init__(self, solver: str, status: str, problem: object | None = None):
        self.solver = solver
        self.status = status
        self.problem = problem
        super().__init__(f"{solver} failed: {status}")


class CodegenError(TvdcmError):
    """Generating or compiling C code failed."""


class SimulationError(TvdcmError):
    """The simulation cannot continue (non-finite state, invalid command)."""


class SimulationUnstable(SimulationError):
    """MuJoCo flagged the simulation (``data.warning``): after a bad acceleration it resets the state.

    Attributes:
        warning: MuJoCo's warning name, e.g. ``BADQACC``.
        time: simulated time of the step that raised it [s].
        text: MuJoCo's own message, if it gave one.
    """

    def __init__(self, warning: str, time: float, text: str = ""):
        self.warning = warning
        self.time = time
        self.text = text
        detail = f": {text}" if text else ""
        super().__init__(f"MuJoCo warning {warning} at t = {time:.3f} s{detail}")
