"""Planner and gripper configuration: YAML files validated by pydantic, exposed as frozen models.

``configs/planner.yaml`` holds the grasp-site tolerances and the GC5 weights; ``configs/grippers/*.yaml``
describe parallel grippers. Unknown keys are errors that name the valid ones.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import ConfigError, UnknownNameError, format_pydantic_error
from .paths import configs_dir, grippers_dir

Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class BoxSpec(_Strict):
    size: tuple[Pos, Pos, Pos]  # [m] x, y, z in the TCP frame


class GripperSpec(_Strict):
    """A parallel gripper. TCP frame: y = closing axis, z = approach (palm → fingertips), x = y × z.

    The TCP sits between the pad centres; each finger spans z in [tip - length, tip] with
    tip = pad_length / 2, and the palm sits behind the fingers.
    """

    name: str
    description: str = ""
    max_opening: Pos  # [m]
    min_opening: NonNeg = 0.0  # [m]
    finger: BoxSpec  # size: pad width (x), thickness (y), length (z) [m]
    pad_length: Pos = 0.02  # [m] contact region at the fingertip, along z
    palm: BoxSpec  # [m]
    clearance: NonNeg = 0.004  # [m] extra opening per side while approaching / checking collision
    payload: Pos = 1.0  # [kg]

    @model_validator(mode="after")
    def _check(self):
        if self.min_opening >= self.max_opening:
            raise ValueError(f"min_opening {self.min_opening} must be < max_opening {self.max_opening}")
        if self.pad_length > self.finger.size[2]:
            raise ValueError("pad_length must not exceed the finger length finger.size[2]")
        return self

    @property
    def tip(self) -> float:
        return self.pad_length / 2

    def boxes(self, opening: float) -> tuple[np.ndarray, np.ndarray]:
        """Gripper boxes at an opening [m]: centres (3, 3) and full sizes (3, 3) in the TCP frame.

        Rows: finger at -y, finger at +y, palm.
        """
        fx, fy, fz = self.finger.size
        px, py, pz = self.palm.size
        zf = self.tip - fz / 2
        half = opening / 2 + fy / 2
        centres = np.array([[0, -half, zf], [0, half, zf], [0, 0, self.tip - fz - pz / 2]])
        sizes = np.array([[fx, fy, fz], [fx, fy, fz], [px, py, pz]])
        return centres, sizes


class GraspConfig(_Strict):
    facet_angle_tol_deg: Pos = 8.0  # coplanar clustering tolerance [deg]
    normal_smoothing_rings: int = Field(2, ge=0, le=5)
    antipodal_tol_deg: Pos = 15.0  # max deviation from exactly opposite normals [deg]
    min_overlap_area: Pos = 6.0e-5  # [m^2] projection overlap needed for a site
    min_pad_area: Pos = 3.0e-5  # [m^2] pad contact measured along the closing axis (a 2 x 15 mm strip)
    min_facet_area: Pos = 5.0e-5  # [m^2] facets smaller than this join no pair
    site_grid_spacing: Pos = 0.01  # [m] grid over large overlaps
    rotation_step_deg: Pos = 15.0  # hand rotation about the closing axis [deg]
    surface_sample_spacing: Pos = 0.005  # [m] ray-cast samples on curved surfaces
    collision_sample_spacing: Pos = 0.0025  # [m] surface points used by the collision pre-test
    max_collision_samples: int = Field(8000, ge=100)  # large objects get a wider spacing
    contact_tol: Pos = 0.003  # [m] re-measured contacts may differ this much from the site
    max_backoff: NonNeg = 0.008  # [m] hand may back off along -approach to clear the support
    support_clearance: NonNeg = 0.002  # [m] gripper kept this far above the support plane
    site_merge_distance: Pos = 0.004  # [m] sites closer than this (same axis) are merged
    rays_on_paired_facets: bool = True  # also cast rays from facets that formed facet-pair sites
    max_sites: int = Field(200, ge=1)
    max_candidates: int = Field(4000, ge=1)
    exact_collision_check: bool = True  # confirm survivors with an exact BVH check


class Weights(_Strict):
    shape: NonNeg = 1.0  # [1]
    collision: NonNeg = 1.0
    functionality: NonNeg = 1.0
    safety: NonNeg = 1.0
    manners: NonNeg = 1.0

    @model_validator(mode="after")
    def _nonzero(self):
        if sum(self.as_array()) <= 0:
            raise ValueError("at least one GC5 weight must be > 0")
        return self

    def as_array(self) -> np.ndarray:
        return np.array([self.shape, self.collision, self.functionality, self.safety, self.manners])


class GC5Config(_Strict):
    weights: Weights = Weights()
    clearance_scale: Pos = 0.02  # [m] clearance that earns a full collision score
    part_margin: NonNeg = 0.002  # [m] parts are inflated by this when testing contact


class Limits(_Strict):
    max_faces: int = Field(500_000, ge=1)
    max_file_bytes: int = Field(200_000_000, ge=1)


class PlannerConfig(_Strict):
    grasps: GraspConfig = GraspConfig()
    gc5: GC5Config = GC5Config()
    limits: Limits = Limits()
    default_gripper: str = "parallel_85"


_SafeLoader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml: ~10x faster than pure Python


def yaml_load(text: str):
    """yaml.safe_load, with libyaml's C loader when it is installed."""
    return yaml.load(text, Loader=_SafeLoader)


def read_yaml_mapping(path: Path, kind: str = "config", error=ConfigError) -> dict:
    """A YAML file whose top level is a mapping; ``error`` (a StudioError class) says what is wrong."""
    try:
        data = yaml_load(Path(path).read_text()) or {}
    except FileNotFoundError:
        raise error(f"{kind} file not found: {path}") from None
    except yaml.YAMLError as exc:
        raise error(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise error(f"{path}: expected a mapping at the top level, got {type(data).__name__}")
    return data


def validate_model(model_cls, data: dict, source, valid_hint: str = "", error=ConfigError):
    """``model_cls.model_validate(data)``; errors become ``error`` with one line per problem, and
    unknown keys get ``valid_hint`` (what the valid keys are) appended."""
    try:
        return model_cls.model_validate(data)
    except ValidationError as exc:
        msg = format_pydantic_error(str(source), exc)
        if "unknown key" in msg and valid_hint:
            msg += f" ({valid_hint})"
        raise error(msg) from None


_CONFIG_CACHE: dict = {}


def load_planner_config(path: str | Path | None = None, **overrides) -> PlannerConfig:
    """Read ``configs/planner.yaml`` (or ``path``); keyword overrides replace top-level sections.
    Files are parsed once per modification time."""
    p = Path(path) if path else configs_dir() / "planner.yaml"
    if not overrides and p.exists():
        key = (str(p.resolve()), p.stat().st_mtime_ns)
        if key not in _CONFIG_CACHE:
            _CONFIG_CACHE[key] = _parse_config(p, {}, True)
        return _CONFIG_CACHE[key]
    return _parse_config(p, overrides, bool(path) or p.exists())


def _parse_config(p: Path, overrides: dict, read: bool) -> PlannerConfig:
    data = read_yaml_mapping(p) if read else {}
    data.update(overrides)
    return validate_model(PlannerConfig, data, p)


def gripper_names() -> list[str]:
    return sorted(p.stem for p in grippers_dir().glob("*.yaml"))


def load_gripper(name_or_path: str | Path) -> GripperSpec:
    """A gripper by name (``configs/grippers/<name>.yaml``) or by path to a YAML file."""
    p = Path(name_or_path)
    if p.suffix not in (".yaml", ".yml"):
        p = grippers_dir() / f"{name_or_path}.yaml"
        if not p.exists():
            raise UnknownNameError("gripper", str(name_or_path), gripper_names())
    return validate_model(GripperSpec, read_yaml_mapping(p), p)
