"""First start on a data folder: the clinician account (it has the admin right) and the demo patient with its
strain maps.

The clinician account is created when there are no accounts: its password is CUFFGUARD_ADMIN_PASSWORD (the
operator's choice: it must pass the password rules, app/core/passwords.py, or the server does not start), or a
random one-time password (there is no default password), written to DATA/initial-admin-password (0600, in the
0700 data folder; never printed, so no log keeps it) and flagged: the account must change it at first login
(every route but PUT /api/users/me/password answers 403 until then, which also deletes the file). The demo patient
(profiles/demo/patient.json and strainmaps.npz) is imported once per data folder; archiving or changing it
later sticks, since a server_state row, committed with the patient, records the import (a crash before its maps
are in leaves the demo patient without maps: upload them).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import NamedTuple

from sqlalchemy.orm import Session

from app.core.config import Settings
from app.core.errors import ServiceError
from app.core.passwords import password_problem
from app.core.security import random_password
from app.models.patient import PatientCreate
from app.models.threshold import ThresholdBase
from app.models.users import UserCreate
from app.store.maps import import_maps
from app.store.patients import create_patient
from app.store.tables import ServerState
from app.store.users import count_users, create_user

DEMO_DONE = "demo_imported"
INITIAL_PASSWORD_FILE = "initial-admin-password"  # in DATA, 0600: the one-time password until it is changed
BOOTSTRAP_USER = "cuffguard-setup"  # recorded as the author of what the first start creates


class FirstStart(NamedTuple):
    admin_username: str | None  # set if the account was created now
    password_file: Path | None  # set if its password was generated: where it is (readable by the owner only)
    demo_patient_id: int | None


class WeakAdminPassword(ValueError):
    """CUFFGUARD_ADMIN_PASSWORD does not pass the password rules (the message says why, not the password)."""


def write_private(path: Path, text: str) -> None:
    """`text` in a new file only its owner can read (0600; an old one is replaced)."""
    path.unlink(missing_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())


def ensure_admin(db: Session, settings: Settings) -> tuple[str | None, Path | None]:
    if count_users(db) > 0:
        return None, None
    username = settings.admin_username
    if settings.admin_password is not None:
        given = settings.admin_password.get_secret_value()
        problem = password_problem(given, username)
        if problem:
            raise WeakAdminPassword(f"CUFFGUARD_ADMIN_PASSWORD: {problem}")
        create_user(db, UserCreate(username=username, role="clinician", password=given, is_admin=True))
        return username, None
    password = random_password()
    path = settings.data_dir / INITIAL_PASSWORD_FILE
    write_private(path, password + "\n")
    create_user(
        db, UserCreate(username=username, role="clinician", password=password, is_admin=True), must_change_password=True
    )
    return username, path


def import_demo(db: Session, settings: Settings) -> int | None:
    if db.get(ServerState, DEMO_DONE) is not None:
        return None
    folder: Path = settings.profiles_dir / "demo"
    profile = folder / "patient.json"
    if not profile.is_file():
        return None
    data = json.loads(profile.read_text(encoding="utf-8"))
    fields = {k: data[k] for k in PatientCreate.model_fields if k in data}
    if "threshold_percent" in data:
        fields["threshold"] = ThresholdBase(overall_percent=data["threshold_percent"])
    db.add(ServerState(key=DEMO_DONE, value="imported"))  # committed with the patient: never imported twice
    patient = create_patient(db, PatientCreate.model_validate(fields), BOOTSTRAP_USER)
    maps = folder / "strainmaps.npz"
    if maps.is_file():
        try:
            with open(maps, "rb") as source:
                import_maps(
                    db, settings.maps_dir, settings.tmp_dir, patient.id, source, maps.name, BOOTSTRAP_USER,
                    settings.max_upload_bytes,
                )  # fmt: skip
        except ServiceError as exc:  # the server still starts; the clinician can upload maps
            print(f"cuffguard: warning: the demo strain maps were not imported: {exc}", file=sys.stderr)
    return patient.id


def first_start(db: Session, settings: Settings) -> FirstStart:
    """The clinician account (WeakAdminPassword before anything is written if the given password is weak), then
    the demo patient."""
    username, password_file = ensure_admin(db, settings)
    try:
        demo = import_demo(db, settings)
    except (OSError, ValueError) as exc:  # a broken shipped profile must not keep the server from starting
        db.rollback()
        print(f"cuffguard: warning: the demo patient was not imported: {exc}", file=sys.stderr)
        demo = None
    return FirstStart(username, password_file, demo)
