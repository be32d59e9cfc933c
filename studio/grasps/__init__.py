"""Grasp sites for parallel grippers (paper §3.1) with a funnel of what survived each filter."""

from .candidates import REJECT_REASONS, GraspCandidates, compute_grasps, support_plane_at_rest
from .funnel import Funnel, Stage
from .sites import Sites

__all__ = ["REJECT_REASONS", "GraspCandidates", "compute_grasps", "support_plane_at_rest", "Funnel",
           "Stage", "Sites"]
