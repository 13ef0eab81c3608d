"""Settings of the server, from `paperviz serve` flags and PAPERVIZ_* environment variables."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict


def _cores() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


class Settings(BaseSettings):
    """host, port: where the server listens (the one port users see); data_dir: where runs and
    uploads are stored and sessions are listed from; max_simulations: how many simulations
    (live tabs and API runs together) may run at once; allowed_origins: the origins browsers
    may connect from (empty: the server's own); cluster: where simulations run (none: here)."""

    model_config = SettingsConfigDict(env_prefix="PAPERVIZ_", extra="forbid")

    host: str = Field("127.0.0.1", description="Interface to listen on (0.0.0.0: every interface).")
    port: int = Field(8000, ge=1, le=65535, description="The one port the server listens on.")
    data_dir: Path = Field(Path("sessions"), description="Folder for recorded runs and uploads.")
    max_simulations: int = Field(default_factory=_cores, ge=1, le=256,
                                 description="Simulations that may run at once (default: the number of cores).")
    allowed_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list, description="Origins allowed to connect, comma-separated (default: the server's own).")
    max_upload_mb: float = Field(200.0, gt=0, le=100_000, description="Largest recording an upload may be (MB).")
    allow_uploads: bool = Field(True, description="Whether recordings may be uploaded.")
    allow_delete: bool = Field(True, description="Whether runs and uploads may be deleted (shipped samples never).")
    stop_grace_s: float = Field(30.0, ge=0, le=3600, description="How long a stop (Ctrl-C, SIGTERM) waits for "
                                "requests in flight, such as API runs, before it interrupts them (s).")
    cluster: str | None = Field(None, description="A Ray cluster for the live demo's simulations (ray://HOST:PORT, "
                                "auto, local[:N]); none: local processes. Also PAPERVIZ_CLUSTER.")

    @field_validator("cluster", mode="before")
    @classmethod
    def _cluster(cls, value: object) -> object:
        from paperviz.studies.executors import resolve_cluster

        return resolve_cluster(value) if isinstance(value, str) else value  # its form; "" → none

    @field_validator("allowed_origins", mode="before")
    @classmethod
    def _split(cls, value: object) -> object:
        if isinstance(value, str):
            return [v.strip().rstrip("/") for v in value.split(",") if v.strip()]
        return value

    @property
    def runs_dir(self) -> Path:
        return self.data_dir / "runs"

    @property
    def max_upload_bytes(self) -> int:
        return int(self.max_upload_mb * 1_000_000)
