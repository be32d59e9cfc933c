"""The funnel: how many candidates survived each filter, and why the others died."""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Stage:
    """One filter stage: ``entered`` candidates, ``survived`` of them, ``died`` by reason."""

    name: str
    unit: str
    entered: int
    survived: int
    died: dict[str, int] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"name": self.name, "unit": self.unit, "entered": self.entered,
                "survived": self.survived, "died": dict(self.died)}


@dataclass(frozen=True)
class Funnel:
    stages: tuple[Stage, ...] = ()

    def add(self, name: str, unit: str, entered: int, survived: int, **died: int) -> "Funnel":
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
