"""What a mode's search returns: the plan's pieces when it succeeded, else its failures."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..gc5 import TERMS
from .failures import Failure, rank

if TYPE_CHECKING:
    from collections.abc import Iterable

    from ..gc5 import ScoredGrasps
    from ..grasps import GraspCandidates


@dataclass(frozen=True)
class UsedGrasp:
    """A grasp used by the plan: arm; T_object_tcp (4, 4); width [m]; contacts (2, 3) object frame;
    scores {shape, collision, functionality, safety, manners, total}; role ('pick', 'present',
    'pick_and_present')."""

    arm: str
    T_object_tcp: np.ndarray
    width: float
    contacts: np.ndarray
    scores: dict
    role: str


def used_grasp(arm: str, cands: GraspCandidates, scored: ScoredGrasps, i: int, role: str) -> UsedGrasp:
    """Candidate i of ``cands`` with its GC5 scores from ``scored``."""
    scores = {**{t: float(scored.terms[i, k]) for k, t in enumerate(TERMS)}, "total": float(scored.total[i])}
    return UsedGrasp(arm, cands.Ts_object_tcp[i], float(cands.widths[i]), cands.contacts[i], scores, role)


@dataclass(frozen=True)
class Outcome:
    """ok when ``failure`` is None. grasps (UsedGrasp, …); segments in execution order; poses
    (4, 4) world; human_grasp_point_object (3,) the receiver's site C; failures (when not ok):
    every one met, most informative first (a plan that succeeded keeps the failures it met in its
    funnel's stages); progress (H2G2): how far the search got (0 pick, 1 pairs, 3 exchange)."""

    failure: Failure | None = None
    grasps: tuple = ()
    segments: tuple = ()
    T_world_object_handover: np.ndarray | None = None
    T_world_object_midair: np.ndarray | None = None
    human_grasp_point_object: np.ndarray | None = None
    failures: tuple = ()
    progress: int = 0

    @property
    def ok(self) -> bool:
        return self.failure is None


def failed(failures: Iterable[Failure], progress: int = 0) -> Outcome:
    """The Outcome of a search that met ``failures`` (in the order met): the most informative leads."""
    ranked = rank(failures)
    if not ranked:
        raise ValueError("a failed Outcome needs at least one Failure")
    return Outcome(ranked[0], failures=ranked, progress=progress)
