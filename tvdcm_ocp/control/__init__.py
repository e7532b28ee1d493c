"""Layer 4: DCM tracking (Sec. IV-D), references, the whole-body QP (:mod:`.wbc`) and walking (:mod:`.walking`)."""

from tvdcm_ocp.control.balance_reference import CoMWaypointReference, natural_frequency, standing_reference
from tvdcm_ocp.control.dcm_controller import DcmCommand, DcmController, DcmGains, DcmReference
from tvdcm_ocp.control.reference import ControlTarget, Measurement, PlanSampler

__all__ = [
    "CoMWaypointReference",
    "ControlTarget",
    "DcmCommand",
    "DcmController",
    "DcmGains",
    "DcmReference",
    "Measurement",
    "PlanSampler",
    "natural_frequency",
    "standing_reference",
]
