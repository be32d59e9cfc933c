"""The grasp funnel's records: one type with the planner's (``studio.funnel``)."""

from ..funnel import Funnel, Stage

__all__ = ["Funnel", "Stage"]
