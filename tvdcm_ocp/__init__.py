"""tvdcm_ocp: humanoid walking on uneven terrain with the time-varying DCM."""

from tvdcm_ocp.errors import (
    CodegenError,
    ConfigError,
    InadmissiblePlanError,
    SimulationError,
    SolverError,
    TvdcmError,
)

__version__ = "0.1.0"

__all__ = [
    "CodegenError",
    "ConfigError",
    "InadmissiblePlanError",
    "SimulationError",
    "SolverError",
    "TvdcmError",
    "__version__",
]
