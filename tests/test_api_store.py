"""The store and the first start: random one-time password, data kept across a restart, migrations match the
tables, orphaned files swept, weak secrets refused outside development."""

from __future__ import annotations

from pathlib import Path

import httpx
import pytest
from alembic.autogenerate import compare_metadata
from alembic.runtime.migration import MigrationContext
from api_server import DEMO_MAPS, ServerProcess, login, patient_body
from pydantic import ValidationError

from app.core.config import Settings
from app.core.errors import Conflict
from app.store import maps as maps_store
from app.store import patients as patients_store
from app.store import usage
from app.store.engine import make_engine, make_sessionmaker
from app.store.migrate import SchemaTooNew, current_revision, head_revision, upgrade
from app.store.tables import Base

pytest_plugins = ("conftest_api",)


def test_first_start_makes_a_one_time_password_and_data_survive_a_restart(tmp_path: Path) -> None:
    server = ServerProcess(tmp_path, env={"CUFFGUARD_ADMIN_PASSWORD": ""}).start()
    try:
        assert "one-time password" in server.output()  # where it is (tests/test_api_first_login.py: the rest)
        one_time = (tmp_path / "initial-admin-password").read_text().strip()
        password = "a password of my own choosing"
        with login(server.url, password=one_time) as c:
            change = {"current_password": one_time, "new_password": password}
            assert c.put("/api/users/me/password", json=change).status_code == 204
        assert (
            httpx.post(f"{server.url}/api/auth/token", json={"username": "clinician", "password": ""}).status_code
            == 422
        )
        with login(server.url, password=password) as c:
            pid = c.post("/api/patients", json=patient_body(name="Survivor")).json()["id"]
            c.put(f"/api/patients/{pid}/threshold", json={"overall_percent": 3.3, "reason": "before restart"})
            with open(DEMO_MAPS, "rb") as f:
                map_id = c.post(f"/api/patients/{pid}/maps", files={"file": ("m.npz", f)}).json()["id"]
            before = [c.get(u).json() for u in ("/api/patients", f"/api/patients/{pid}/threshold/history")]
    finally:
        server.stop()
    again = ServerProcess(tmp_path, env={"CUFFGUARD_ADMIN_PASSWORD": ""}).start()
    try:
        assert "one-time password" not in again.output() and "demo patient" not in again.output()
        with login(again.url, password=password) as c:
            after = [c.get(u).json() for u in ("/api/patients", f"/api/patients/{pid}/threshold/history")]
            assert after == before
            download = c.get(f"/api/patients/{pid}/maps/{map_id}/file")
            assert download.content == DEMO_MAPS.read_bytes()
    finally:
        again.stop()


def test_migrations_build_exactly_the_tables(tmp_path: Path) -> None:
    engine = make_engine(tmp_path / "db.sqlite3")
    upgrade(engine)
    upgrade(engine)  # idempotent
    assert current_revision(engine) == head_revision()
    with engine.connect() as connection:
        assert compare_metadata(MigrationContext.configure(connection), Base.metadata) == []


def test_orphan_files_are_swept_and_in_use_maps_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from app.main import start

    settings = Settings(data_dir=tmp_path, admin_password="long-enough-password", environment="development")
    context = start(settings)
    orphan = settings.maps_dir / ("0" * 32 + ".npz")
    orphan.write_bytes(b"left by a crash")
    (settings.tmp_dir / "upload-x.npz").write_bytes(b"half an upload")
    with context.sessions() as db:
        removed = maps_store.sweep_orphans(db, settings.maps_dir, settings.tmp_dir)
        assert sorted(removed) == sorted([orphan.name, "upload-x.npz"])
        row = maps_store.list_maps(db, 1)[0]  # the demo patient's maps
        monkeypatch.setattr(maps_store, "sessions_using_maps", lambda db, map_id: ["session 7 (running)"])
        with pytest.raises(Conflict, match="session 7"):
            maps_store.delete_maps(db, settings.maps_dir, 1, row.id)
        assert maps_store.stored_path(settings.maps_dir, row).exists()
    with context.sessions() as db:
        assert usage.sessions_using_maps(db, 1) == []  # no session uses them (tests/test_api_sessions.py: one does)
    context.close()


@pytest.mark.parametrize(
    "env",
    [
        {"CUFFGUARD_SECRET_KEY": "changethis"},
        {"CUFFGUARD_SECRET_KEY": "short"},
        {"CUFFGUARD_ADMIN_PASSWORD": "changethis"},
        {"CUFFGUARD_PORT": "70000"},
        {"CUFFGUARD_ENV": "staging"},
    ],
)
def test_settings_refuse_weak_secrets_and_bad_values(env: dict[str, str]) -> None:
    with pytest.raises(ValidationError):
        Settings.from_env(env)


def test_settings_from_env_and_dev_mode() -> None:
    s = Settings.from_env({"CUFFGUARD_PORT": "9001", "CUFFGUARD_DATA": "/tmp/x"}, host="0.0.0.0")
    assert (s.port, s.data_dir, s.host, s.secret_key) == (9001, Path("/tmp/x"), "0.0.0.0", None)
    dev = Settings.from_env({"CUFFGUARD_ENV": "development", "CUFFGUARD_SECRET_KEY": "changethis"})
    assert dev.secret_key is not None
    assert maps_store.safe_label("..\\..\\evil<>.npz") == "evil__.npz" and maps_store.safe_label("") == "strainmaps.npz"


def test_sessionmaker_is_built_per_engine(tmp_path: Path) -> None:
    engine = make_engine(tmp_path / "a.sqlite3")
    with make_sessionmaker(engine)() as db, db.connection() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"
        assert conn.exec_driver_sql("PRAGMA synchronous").scalar() == 2  # FULL
        assert conn.exec_driver_sql("PRAGMA foreign_keys").scalar() == 1


def test_a_broken_demo_profile_does_not_stop_the_first_start(tmp_path: Path) -> None:
    from app.main import start

    demo = tmp_path / "profiles" / "demo"
    demo.mkdir(parents=True)
    (demo / "patient.json").write_text(
        '{"name": "Demo", "upper_arm_length_m": 0.3, "body_mass_kg": 75,'
        ' "affected_side": "right", "p_base_shoulder_m": [0, 0.9, 0.8]}'
    )
    (demo / "strainmaps.npz").write_bytes(b"not a strain-map file")
    settings = Settings(
        data_dir=tmp_path / "data", profiles_dir=tmp_path / "profiles", admin_password="long-enough-password"
    )
    context = start(settings)
    with context.sessions() as db:
        (patient,) = patients_store.list_patients(db)
        assert patient.name == "Demo" and maps_store.list_maps(db, patient.id) == []
    assert list(settings.maps_dir.iterdir()) == [] and list(settings.tmp_dir.iterdir()) == []
    context.close()
    (demo / "patient.json").write_text("{broken")
    context = start(
        Settings(
            data_dir=tmp_path / "data2", profiles_dir=tmp_path / "profiles", admin_password="another-long-password"
        )
    )
    with context.sessions() as db:
        assert patients_store.list_patients(db) == []
    context.close()


def test_control_profile_is_what_the_control_process_takes(tmp_path: Path) -> None:
    from app.main import start
    from app.models.threshold import ThresholdBase
    from controller.control.config import PatientPlacement, SessionConfig

    context = start(Settings(data_dir=tmp_path, admin_password="long-enough-password"))
    with context.sessions() as db:
        demo = patients_store.get_patient(db, 1)
        row = maps_store.latest_maps(db, 1)
        placement = PatientPlacement(**patients_store.control_profile(demo))
        threshold = ThresholdBase.model_validate(demo.threshold).for_zones(tuple(row.tendons))
        config = SessionConfig(
            patient=placement,
            maps_path=maps_store.stored_path(context.settings.maps_dir, row),
            threshold=threshold,
            log_path=tmp_path / "session.mcap",
        )
    assert config.patient.upper_arm_length_m == demo.upper_arm_length_m and config.threshold == 2.4
    context.close()


def test_one_server_per_data_folder_and_no_newer_schema(server: ServerProcess, tmp_path: Path) -> None:
    with pytest.raises(RuntimeError, match="another cuffguard server is running"):
        ServerProcess(server.data_dir).start()
    engine = make_engine(tmp_path / "db.sqlite3")
    upgrade(engine)
    with engine.begin() as connection:
        connection.exec_driver_sql("UPDATE alembic_version SET version_num = '9999'")
    with pytest.raises(SchemaTooNew, match="newer than this cuffguard knows"):
        upgrade(engine)
