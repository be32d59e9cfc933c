"""API settings: defaults, overridden by environment variables ``HSTUDIO_<NAME>`` (docs/api.md)."""

from __future__ import annotations

from pathlib import Path

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """Every field can be set as an environment variable: ``HSTUDIO_PORT=9000``,
    ``HSTUDIO_CORS_ORIGINS='["http://localhost:3000"]'``."""

    model_config = SettingsConfigDict(env_prefix="HSTUDIO_", extra="forbid")

    host: str = Field("127.0.0.1", description="interface to bind; 127.0.0.1 unless you mean to expose it")
    port: int = Field(8000, ge=0, le=65535, description="API port (0: any free port)")
    data_dir: Path = Field(Path("hstudio-data"), description="uploads, zones, plans and jobs live here")
    max_body_bytes: int = Field(50_000_000, ge=1, description="request body limit (Content-Length and chunked)")
    max_faces: int = Field(500_000, ge=1, description="uploaded meshes with more faces are refused")
    workers: int = Field(2, ge=1, le=64, description="planner worker processes")
    queue_size: int = Field(16, ge=0, description="plan jobs waiting beyond the running ones; then 429")
    job_timeout: float = Field(120.0, gt=0, le=86_400, description="[s] wall-clock limit of one plan job: past it "
                               "the worker is killed and the job ends with status 'timeout' and its stage")
    grasp_time_limit: float = Field(60.0, gt=0, le=3600, description="[s] wall-clock limit of one grasp search (POST "
                                    "/grasps; and of a plan's resting-pose search): past it the answer is 503 with "
                                    "Retry-After, naming the limit (the planner config's grasps.time_limit)")
    cors_origins: list[str] = Field(default_factory=list, description="origins trusted besides the server's own: "
                                    "CORS, state-changing requests and the studio's WebSocket (none by default)")
    allowed_hosts: list[str] = Field(default_factory=list, description="names a request's Host may give besides "
                                     "127.0.0.1, localhost, [::1] and the bound address ('name' or 'name:port')")
    token: str | None = Field(None, min_length=16, description="access token every request must carry; needed "
                              "(generated and printed by hstudio when not given) when host is not loopback")
    max_grasp_rows: int = Field(2000, ge=1, description="most grasp candidates returned by POST /grasps")
