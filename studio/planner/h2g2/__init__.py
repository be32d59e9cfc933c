"""H2G2 (paper §3.2): hand 1 picks the object and carries it to a mid-air pose, hand 2 takes it
there with a grasp that satisfies all of GC5 at the presentation, hand 1 lets go and backs off,
hand 2 hands it over.

Stages, one file each: ``poses`` (the mid-air poses), ``sets`` (set 1 at the pick and at mid-air,
set 2), ``pairs`` (the box test and the pair ranking), ``exchange`` (the motions of one pair),
``search`` (both hand orders, pose by pose, with the funnel).
"""

from .search import plan_h2g2

__all__ = ["plan_h2g2"]
