"""Typed settings of the session server, read from flags and the environment.

    CUFFGUARD_HOST               bind address (default 127.0.0.1)
    CUFFGUARD_PORT               TCP port, 0..65535 (default 8000; 0 = any free port)
    CUFFGUARD_DATA               data folder: the store, map files, the token secret (default ./data)
    CUFFGUARD_ENV                development | production (default production)
    CUFFGUARD_SECRET_KEY         token signing secret (>= 32 characters); default: generated once and kept in
                                 DATA/secret_key (mode 0600)
    CUFFGUARD_TOKEN_MINUTES      bearer token lifetime in minutes, 1..1440 (default 60)
    CUFFGUARD_ADMIN_USERNAME     the clinician account created on first start (default clinician)
    CUFFGUARD_ADMIN_PASSWORD     its password (app/core/passwords.py's rules at the first start; >= 8 characters
                                 always); default: a random one-time password in DATA/initial-admin-password
                                 (0600, never printed), to be changed at the first login
    CUFFGUARD_PROFILES           where the shipped profiles are (the demo patient is imported on first start)
    CUFFGUARD_WEB                where the browser pages are (default web/ beside the code)
    CUFFGUARD_VIEWER_PORT        TCP port of the 3D strain-sphere view (viser; default 8081, 0 = any free,
                                 off = no 3D view; a taken port: viser takes the next free one)
    CUFFGUARD_FOXGLOVE_LIVE      1: every session is served live to Foxglove (its WebSocket protocol) on a loopback
                                 port of its own, reached through /api/sessions/{id}/foxglove (default 0: off)
    CUFFGUARD_FOXGLOVE_ORIGINS   the web origins, besides the server's own, whose pages may open that WebSocket:
                                 comma-separated scheme://host[:port] or null, no wildcards or paths (default
                                 https://app.foxglove.dev, Foxglove's web app; app/core/origins.py)
    CUFFGUARD_PUBLIC_DOCS        1: /docs and /openapi.json for anyone (default 0: for logged-in users only)
    CUFFGUARD_MAP_SCHEDULER      a Dask scheduler (tls://host:port or tcp://host:port) for strain-map jobs;
                                 default none: a job runs on this machine (its workers in a local cluster)
    CUFFGUARD_FRI_ROBOT          a KUKA robot over FRI that sessions may run on: HOST[:PORT], the robot controller's
                                 address and the client's UDP port (default 30200; app/core/robots.py); default
                                 none: only the MuJoCo stand-in
    CUFFGUARD_FRI_SEND_PERIOD_MS the send period its robot application is set to, 1..5 ms (default 2: 500 Hz)
    CUFFGUARD_LOG_PATIENT_NAME   1: the session logs name the patient by name (default 0: by id, "patient 12";
                                 a log leaves the clinic more often than the store does)
    CUFFGUARD_TIMEZONE           the clinic's time zone (an IANA name: Europe/Amsterdam; default UTC): the times
                                 the dashboard, the reports and the audit export show (stored and in the API: UTC)

There is no default secret and no default password. A given secret or password that is a known placeholder
("changethis", ...) or too short is refused outside development.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Literal, Self
from zoneinfo import ZoneInfo, ZoneInfoNotFoundError

from pydantic import BaseModel, ConfigDict, Field, SecretStr, field_validator, model_validator

from app.core.origins import FOXGLOVE_WEB_APP, parse_origins
from app.core.paths import profiles_dir, web_dir
from app.core.robots import FriRobot

PLACEHOLDER_SECRETS = frozenset({"changethis", "changeme", "secret", "password", "admin", "cuffguard"})
MIN_SECRET_CHARS = 32
MIN_PASSWORD_CHARS = 8


class Settings(BaseModel):
    """The server's settings. Built by Settings.from_env() (and flags), never at import time."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    host: str = Field(default="127.0.0.1", min_length=1, description="bind address")
    port: int = Field(default=8000, ge=0, le=65535, description="TCP port (0: any free port)")
    data_dir: Path = Field(default=Path("data"), description="data folder")
    environment: Literal["development", "production"] = "production"
    secret_key: SecretStr | None = Field(default=None, description="token signing secret; None: DATA/secret_key")
    token_minutes: int = Field(default=60, ge=1, le=1440, description="bearer token lifetime in minutes")
    admin_username: str = Field(default="clinician", min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.-]+$")
    admin_password: SecretStr | None = Field(default=None, description="first clinician's password; None: random")
    profiles_dir: Path = Field(default_factory=profiles_dir, description="shipped profiles (the demo patient)")
    web_dir: Path = Field(default_factory=web_dir, description="the browser pages (dashboard, patient view)")
    viewer_port: int | None = Field(default=8081, ge=0, le=65535, description="3D view (viser) port; None: off")
    foxglove_live: bool = Field(
        default=False, description="sessions served live to Foxglove (a loopback port each, through the API); off"
    )
    foxglove_origins: tuple[str, ...] = Field(
        default=(FOXGLOVE_WEB_APP,),
        description="origins besides the server's own whose pages may open the live Foxglove WebSocket",
    )
    map_scheduler: str | None = Field(
        default=None, pattern=r"^(tcp|tls)://\S+$", description="Dask scheduler for map jobs; None: this machine"
    )
    max_upload_bytes: int = Field(default=256 * 1024 * 1024, ge=1, description="largest strain-map upload in bytes")
    public_docs: bool = Field(default=False, description="the API docs and schema for anyone, not only logged in")
    log_patient_name: bool = Field(
        default=False, description="the session log names the patient by name; False: by id ('patient 12')"
    )
    fri_robot: FriRobot | None = Field(default=None, description="a robot over FRI; None: the stand-in only")
    timezone: str = Field(
        default="UTC", min_length=1, max_length=64, description="the clinic's time zone (IANA name) for display"
    )

    @field_validator("timezone")
    @classmethod
    def _known_zone(cls, name: str) -> str:
        """An IANA time zone this machine knows (zoneinfo), e.g. Europe/Amsterdam."""
        try:
            ZoneInfo(name)
        except (ZoneInfoNotFoundError, ValueError) as exc:
            raise ValueError(f"{name!r} is not a time zone this machine knows (an IANA name: Europe/Oslo)") from exc
        return name

    @model_validator(mode="before")
    @classmethod
    def _fri_robot(cls, data: object) -> object:
        """fri_robot as HOST[:PORT] (flag or environment), with fri_send_period_ms beside it."""
        if isinstance(data, Mapping):
            data = dict(data)
            period = data.pop("fri_send_period_ms", None)
            if isinstance(data.get("fri_robot"), str):
                data["fri_robot"] = FriRobot.parse(data["fri_robot"], None if period is None else int(period))
        return data

    @field_validator("foxglove_origins", mode="before")
    @classmethod
    def _origins(cls, value: object) -> object:
        """Comma-separated (flag or environment) or a sequence; each scheme://host[:port] or null (parse_origin)."""
        if isinstance(value, (str, list, tuple)):
            try:
                return parse_origins(value)
            except ValueError as exc:
                raise ValueError(f"CUFFGUARD_FOXGLOVE_ORIGINS (--foxglove-origins): {exc}") from exc
        return value

    @field_validator("viewer_port", mode="before")
    @classmethod
    def _viewer_off(cls, value: object) -> object:
        """'off' (flag or environment): no 3D view."""
        return None if isinstance(value, str) and value.strip().lower() == "off" else value

    @model_validator(mode="after")
    def _refuse_weak_secrets(self) -> Self:
        if self.environment == "development":
            return self
        if self.secret_key is not None:
            key = self.secret_key.get_secret_value()
            if key.lower() in PLACEHOLDER_SECRETS or len(key) < MIN_SECRET_CHARS:
                raise ValueError(
                    f"CUFFGUARD_SECRET_KEY is a placeholder or shorter than {MIN_SECRET_CHARS} characters;"
                    " unset it to have one generated in the data folder"
                )
        if self.admin_password is not None:
            pw = self.admin_password.get_secret_value()
            if pw.lower() in PLACEHOLDER_SECRETS or len(pw) < MIN_PASSWORD_CHARS:
                raise ValueError(
                    f"CUFFGUARD_ADMIN_PASSWORD is a placeholder or shorter than {MIN_PASSWORD_CHARS} characters"
                )
        return self

    @property
    def db_path(self) -> Path:
        return self.data_dir / "cuffguard.sqlite3"

    @property
    def maps_dir(self) -> Path:
        return self.data_dir / "maps"

    @property
    def tmp_dir(self) -> Path:
        return self.data_dir / "tmp"

    @classmethod
    def from_env(cls, env: Mapping[str, str] | None = None, **overrides: object) -> Settings:
        """Settings from the environment (CUFFGUARD_*), then `overrides` (e.g. command-line flags) on top;
        overrides that are None are ignored."""
        env = os.environ if env is None else env
        keys = {
            "host": "CUFFGUARD_HOST",
            "port": "CUFFGUARD_PORT",
            "data_dir": "CUFFGUARD_DATA",
            "environment": "CUFFGUARD_ENV",
            "secret_key": "CUFFGUARD_SECRET_KEY",
            "token_minutes": "CUFFGUARD_TOKEN_MINUTES",
            "admin_username": "CUFFGUARD_ADMIN_USERNAME",
            "admin_password": "CUFFGUARD_ADMIN_PASSWORD",
            "profiles_dir": "CUFFGUARD_PROFILES",
            "web_dir": "CUFFGUARD_WEB",
            "viewer_port": "CUFFGUARD_VIEWER_PORT",
            "foxglove_live": "CUFFGUARD_FOXGLOVE_LIVE",
            "foxglove_origins": "CUFFGUARD_FOXGLOVE_ORIGINS",
            "map_scheduler": "CUFFGUARD_MAP_SCHEDULER",
            "public_docs": "CUFFGUARD_PUBLIC_DOCS",
            "log_patient_name": "CUFFGUARD_LOG_PATIENT_NAME",
            "fri_robot": "CUFFGUARD_FRI_ROBOT",
            "fri_send_period_ms": "CUFFGUARD_FRI_SEND_PERIOD_MS",
            "timezone": "CUFFGUARD_TIMEZONE",
        }
        values: dict[str, object] = {field: env[var] for field, var in keys.items() if env.get(var)}
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls.model_validate(values)
