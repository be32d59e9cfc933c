"""The handover planner: presentation poses, direct and H2G2 modes, segments, plan JSON."""

from .handover import MODES, STATUSES, HandoverPlan, UsedGrasp, plan_handover
from .motion import Segment

__all__ = ["MODES", "STATUSES", "HandoverPlan", "UsedGrasp", "plan_handover", "Segment"]
