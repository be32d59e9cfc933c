"""Pydantic building blocks shared by every validated format (configs, object.yaml, robot.yaml,
scenes, REST bodies): one strict base model, the number types and a pose.

``Strict`` refuses unknown keys (the error names them), NaN and infinity, and its instances are
frozen, hence hashable (a ``PlannerConfig`` is a cache key).
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .geometry import make_T, rpy_to_matrix

F = Annotated[float, Field(allow_inf_nan=False)]  # a finite float
Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]  # a finite float > 0
NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]  # a finite float >= 0
Vec3 = tuple[F, F, F]  # a 3-vector of finite floats (YAML and JSON lists of three numbers)


class Strict(BaseModel):
    """A frozen model that forbids unknown keys and non-finite numbers."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class PoseSpec(Strict):
    """A pose in YAML: position [m] and extrinsic x-y-z roll/pitch/yaw [rad] (as in URDF)."""

    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)

    def matrix(self) -> np.ndarray:
        """The pose as a 4×4 matrix."""
        return make_T(rpy_to_matrix(self.rpy), np.asarray(self.xyz, float))
