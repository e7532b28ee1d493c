"""Layer 2a: footsteps, terrain and the references the planner tracks (ZMP/eCMP, CoM height)."""

from tvdcm_ocp.references.com_height import com_height_trajectory
from tvdcm_ocp.references.footsteps import (
    FootPose,
    Footstep,
    FootstepPlan,
    Phase,
    PhaseKind,
    Side,
    SoleGeometry,
)
from tvdcm_ocp.references.generators import cinder_blocks, stairs, terrain_for, walk_footsteps
from tvdcm_ocp.references.polynomials import PiecewisePolynomial, piecewise_hermite
from tvdcm_ocp.references.sampled import References, sample_references, time_grid
from tvdcm_ocp.references.terrain import Box, Terrain
from tvdcm_ocp.references.zmp import ZmpParams, ecmp_from_zmp, zmp_trajectory

__all__ = [
    "Box",
    "FootPose",
    "Footstep",
    "FootstepPlan",
    "Phase",
    "PhaseKind",
    "PiecewisePolynomial",
    "References",
    "Side",
    "SoleGeometry",
    "Terrain",
    "ZmpParams",
    "cinder_blocks",
    "com_height_trajectory",
    "ecmp_from_zmp",
    "piecewise_hermite",
    "sample_references",
    "stairs",
    "terrain_for",
    "time_grid",
    "walk_footsteps",
    "zmp_trajectory",
]
