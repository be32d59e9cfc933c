"""The handover planner, as stages a newcomer can name:

- ``context``: what one planning call shares (scene, checkers, budget, funnel);
- ``grasp_policy``: which grasps an arm can use where the object lies (also the studio's);
- ``moves``: IK with collision, the pick reach, the presentation, paths between configurations;
- ``segments``: the six segments of one arm;
- ``direct``: one hand picks and presents; ``h2g2/``: the mid-air regrasp (poses, sets, pairs,
  exchange, search);
- ``handover``: ``plan_handover`` on top; ``failures``: typed failures and statuses;
- ``motion``: Cartesian and joint-space paths, timing; ``presentation``: how it is held out;
- ``plan_json`` / ``validate``: the plan JSON document and its replay check.
"""

from .failures import STATUSES, Failure
from .handover import MODES, HandoverPlan, plan_handover, plan_world
from .motion import Segment
from .outcome import UsedGrasp

__all__ = ["MODES", "STATUSES", "Failure", "HandoverPlan", "UsedGrasp", "plan_handover", "plan_world", "Segment"]
