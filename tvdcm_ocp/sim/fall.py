"""Fall detection from the simulated state."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tvdcm_ocp.errors import ConfigError


@dataclass(frozen=True)
class FallDetector:
    """A fall is a base below ``min_base_height`` [m] above the lower sole, a trunk tilt above
    ``max_tilt`` [rad], or no foot contact for longer than ``max_flight`` [s] (balance has no flight).

    A run survives only if its controller worked, too: the whole-body QP may fall back (hold the
    last torques, then the posture) on at most ``max_fallback_share`` of the control ticks and for
    at most ``max_fallback_time`` [s] in a row (50 ticks at 500 Hz, the fallback's own hold time).
    Every shipped balance and walk result has no fallback tick at all.
    """

    min_base_height: float = 0.6
    max_tilt: float = 0.8
    max_flight: float = 0.1
    max_fallback_share: float = 0.02
    max_fallback_time: float = 0.1

    def __post_init__(self):
        for name in ("min_base_height", "max_tilt", "max_flight", "max_fallback_time"):
            v = getattr(self, name)
            if not math.isfinite(v) or v <= 0:
                raise ConfigError(f"fall.{name}", f"must be positive, got {v}")
        if not 0 <= self.max_fallback_share <= 1:
            raise ConfigError("fall.max_fallback_share", f"must lie in [0, 1], got {self.max_fallback_share}")

    def check(self, base_height: float, base_rotation: np.ndarray, flight_time: float) -> str | None:
        """Reason of the fall, or None."""
        if base_height < self.min_base_height:
            return f"base height {base_height:.3f} m < {self.min_base_height} m"
        tilt = math.acos(max(-1.0, min(1.0, float(base_rotation[2, 2]))))
        if tilt > self.max_tilt:
            return f"trunk tilt {tilt:.2f} rad > {self.max_tilt} rad"
        if flight_time > self.max_flight:
            return f"no foot contact for {flight_time:.3f} s"
        return None
