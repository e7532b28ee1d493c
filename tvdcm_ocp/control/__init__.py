"""Layer 4: DCM tracking (Sec. IV-D), references, and the whole-body QP (:mod:`.wbc`)."""

from tvdcm_ocp.control.balance_reference import CoMWaypointReference, natural_frequency, standing_reference
from tvdcm_ocp.control.dcm_controller import DcmCommand, DcmController, DcmGains, DcmReference
from tvdcm_ocp.control.reference import ControlTarget, PlanSampler

__all__ = [
    "CoMWaypointReference",
    "ControlTarget",
    "DcmCommand",
    "DcmController",
    "DcmGains",
    "DcmReference",
    "PlanSampler",
    "natural_frequency",
    "standing_reference",
]
