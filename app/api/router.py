"""All routes of the API."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.routes import (
    audit,
    auth,
    clinicians,
    jobs,
    maps,
    options,
    patients,
    plans,
    progress,
    registration,
    reports,
    session_data,
    session_safety,
    sessions,
    thresholds,
    users,
    zones,
)

api_router = APIRouter()
for module in (
    auth,
    audit,
    users,
    options,
    patients,
    clinicians,
    plans,
    progress,
    registration,
    thresholds,
    maps,
    jobs,
    zones,
    sessions,
    session_safety,
    session_data,
    reports,
):
    api_router.include_router(module.router)
