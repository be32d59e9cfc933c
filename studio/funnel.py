"""The funnel: how many candidates survived each stage, and why the others died.

One record type serves the grasp-site search (``compute_grasps``) and the handover planner
(``plan_handover``): a ``Stage`` has a human-readable ``name`` and causes, and a stable ``id``
beside them for programs (``'direct'``, ``'h2g2 left->right mid-air pose 3'``).
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Count:
    """One count of a stage: stable ``id`` ('set1_pick'), human-readable ``label``, ``n``."""

    id: str
    label: str
    n: int


@dataclass(frozen=True)
class Stage:
    """One stage: ``entered`` candidates, ``survived`` of them, ``died`` {cause: count}.

    Planner stages also carry ``id``, the ``counts`` along the stage (the first entered, the last
    survived), ``failures`` (``planner.failures.Failure``, most informative first) and times [s]:
    ``time`` in all, ``pair_search_time`` without the exchange motions (H2G2's mid-air poses).
    """

    name: str
    unit: str
    entered: int
    survived: int
    died: dict[str, int] = field(default_factory=dict)
    id: str = ""
    counts: tuple[Count, ...] = ()
    failures: tuple = ()
    time: float | None = None
    pair_search_time: float | None = None

    def count(self, id_: str) -> int:
        """The count named ``id_`` (KeyError listing the valid ids)."""
        for c in self.counts:
            if c.id == id_:
                return c.n
        raise KeyError(f"no count {id_!r} in stage {self.name!r}; counts: {', '.join(c.id for c in self.counts)}")

    def to_dict(self, include_timing: bool = True) -> dict:
        """Plain data; the planner's fields only where set (the grasp funnel's document is unchanged)."""
        out = {"name": self.name, "unit": self.unit, "entered": self.entered, "survived": self.survived,
               "died": dict(self.died)}
        if self.id:
            out["id"] = self.id
        if self.counts:
            out["counts"] = [{"id": c.id, "label": c.label, "n": c.n} for c in self.counts]
        if self.failures:
            out["failures"] = [f.to_dict() for f in self.failures]
        for key in ("time", "pair_search_time"):
            if include_timing and getattr(self, key) is not None:
                out[key] = getattr(self, key)
        return out


def make_stage(id_: str, name: str, unit: str, counts: list[tuple[str, str, int]], died: dict[str, int],
               failures=(), **times) -> Stage:
    """A planner stage from its counts [(id, label, n)], first entered, last survived."""
    cs = tuple(Count(i, label, int(n)) for i, label, n in counts)
    return Stage(name, unit, cs[0].n if cs else 0, cs[-1].n if cs else 0, dict(died), id_, cs, tuple(failures),
                 **times)


@dataclass(frozen=True)
class Funnel:
    stages: tuple[Stage, ...] = ()

    def add(self, name: str, unit: str, entered: int, survived: int, **died: int) -> Funnel:
        clean = {k.replace("_", " "): int(v) for k, v in died.items() if v}
        return Funnel(self.stages + (Stage(name, unit, int(entered), int(survived), clean),))

    def __getitem__(self, name: str) -> Stage:
        for s in self.stages:
            if s.name == name:
                return s
        raise KeyError(f"no funnel stage {name!r}; stages: {', '.join(s.name for s in self.stages)}")

    def to_list(self) -> list[dict]:
        return [s.to_dict() for s in self.stages]

    def summary(self) -> str:
        """Why the funnel ended where it did, in one line."""
        for s in self.stages:
            if s.survived == 0:
                why = ", ".join(f"{v} {k}" for k, v in s.died.items()) or "nothing entered"
                return f"no {s.unit} survived '{s.name}' ({why})"
        last = self.stages[-1] if self.stages else None
        return f"{last.survived} {last.unit} survived" if last else "empty funnel"
