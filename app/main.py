"""The session server's FastAPI app: create_app() builds it; its lifespan builds everything else.

At start (the lifespan, never at import): settings (given, or from the environment), the data folder
(DATA/maps, DATA/tmp, DATA/sessions, mode 0700; the database 0600: app.core.data_dir), the token secret
(CUFFGUARD_SECRET_KEY, or DATA/secret_key, 0600), the SQLite store migrated to the newest schema, orphaned
files swept, on a fresh data folder the demo patient and the clinician account (see app.store.bootstrap), the
job runner (interrupted jobs resume) and the session supervisor (sessions that were running are adopted or
reconciled).
The browser pages (app.api.routes.web): the dashboard at /, the patient view at /patient/{id}, the
OpenAPI docs at /docs (served from a bundled Swagger UI: no internet access needed).
"""

from __future__ import annotations

import fcntl
import os
import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from fastapi import FastAPI

from app.api import errors
from app.api.context import AppContext
from app.api.request_gate import RequestGate
from app.api.router import api_router
from app.api.routes import foxglove_proxy, viewer, viewer_proxy, web, web_libs
from app.api.security_headers import SecurityHeaders
from app.core import data_dir
from app.core.config import Settings
from app.core.security import load_or_create_secret
from app.jobs.runner import JobRunner
from app.sessions.supervisor import SessionSupervisor
from app.store.bootstrap import first_start
from app.store.engine import make_engine, make_sessionmaker
from app.store.jobs import requeue_interrupted
from app.store.maps import sweep_orphans
from app.store.migrate import upgrade
from app.store.sessions import sessions_dir
from app.viewer3d import StrainSphereViewer

VIEWER_HOST = "127.0.0.1"  # viser: loopback only; the network reaches it through the authenticated proxy
DESCRIPTION = """cuffguard's session server: patients, thresholds, strain maps, zone previews and sessions.

Log in at `POST /api/auth/token` (username + password, form or JSON) and send
`Authorization: Bearer <token>` with every other request. Angles in degrees, lengths in m, mass in kg,
strain in percent. See docs/api.md."""


def prepare_data_dir(settings: Settings) -> None:
    """DATA and its folders 0700, the database 0600; wider ones tightened, another user's refused."""
    folders = (settings.maps_dir, settings.tmp_dir, sessions_dir(settings.data_dir))
    data_dir.prepare_data_dir(settings.data_dir, folders, settings.db_path)


class DataFolderInUse(RuntimeError):
    """Another server runs on this data folder."""


def lock_data_dir(settings: Settings) -> int:
    """An exclusive lock on DATA/server.lock for the server's lifetime (released when the process ends)."""
    fd = os.open(settings.data_dir / "server.lock", os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        os.close(fd)
        raise DataFolderInUse(f"another cuffguard server is running on {settings.data_dir}") from None
    return fd


def start(settings: Settings) -> AppContext:
    """Everything the app needs, on an existing or a fresh data folder."""
    prepare_data_dir(settings)
    lock = lock_data_dir(settings)
    secret = settings.secret_key.get_secret_value() if settings.secret_key else load_or_create_secret(settings.data_dir)
    engine = make_engine(settings.db_path)
    upgrade(engine)
    sessions = make_sessionmaker(engine)
    with sessions() as db:
        sweep_orphans(db, settings.maps_dir, settings.tmp_dir)
        done = first_start(db, settings)
        requeued = requeue_interrupted(db)
    if requeued:
        print(f"cuffguard: resuming interrupted job(s) {requeued}", flush=True)
    if done.demo_patient_id is not None:
        print(f"cuffguard: imported the demo patient (id {done.demo_patient_id})", flush=True)
    if done.admin_username is not None:
        if done.password_file is not None:  # never the password itself: console output ends up in logs
            print(
                f"cuffguard: created the clinician account {done.admin_username!r} with a one-time password, in "
                f"{done.password_file} (readable by this user only); log in with it and choose your own (the "
                "dashboard asks; PUT /api/users/me/password), which deletes the file",
                flush=True,
            )
        else:
            print(f"cuffguard: created the clinician account {done.admin_username!r} (CUFFGUARD_ADMIN_PASSWORD)")
    jobs = JobRunner(sessions, settings)
    supervisor = SessionSupervisor(sessions, settings)
    return AppContext(
        settings=settings, engine=engine, sessions=sessions, secret=secret, jobs=jobs, supervisor=supervisor,
        lock_fd=lock,
    )  # fmt: skip


def start_viewer(context: AppContext) -> StrainSphereViewer | None:
    """The 3D strain-sphere view on Settings.viewer_port of 127.0.0.1 only (viser takes the next free port if that
    one is taken; the real one is printed and in GET /api/viewer), or None (off, or it cannot start: said, not
    fatal). Browsers reach it only through the API, authenticated (app/api/routes/viewer_proxy.py)."""
    s = context.settings
    if s.viewer_port is None:
        return None
    view3d = StrainSphereViewer(VIEWER_HOST, s.viewer_port, context.sessions, context.supervisor)
    try:
        view3d.start()
    except OSError as exc:
        print(f"cuffguard: no 3D view: port {s.viewer_port} cannot be bound ({exc}); --viewer-port to choose",
              flush=True)  # fmt: skip
        view3d.stop()
        return None
    print(f"cuffguard: 3D strain-sphere view on {VIEWER_HOST}:{view3d.port}, served at /api/sessions/ID/viewer/",
          flush=True)  # fmt: skip
    return view3d


def create_app(settings: Settings | None = None) -> FastAPI:
    """The app. `settings` None: read from the environment when the app starts."""

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        context = start(settings or Settings.from_env())
        app.state.context = context
        context.jobs.start()
        reconciled = context.supervisor.start()
        if reconciled:
            print(f"cuffguard: reconciled session(s) {reconciled} that were running", flush=True)
        app.state.viewer = start_viewer(context)
        try:
            yield
        finally:
            if app.state.viewer is not None:
                app.state.viewer.stop()
            context.supervisor.stop()
            context.jobs.stop()
            context.close()
            sys.stdout.flush()

    app = FastAPI(
        title="cuffguard", version="0.1.0", description=DESCRIPTION, lifespan=lifespan, docs_url=None, redoc_url=None,
        openapi_url=None,  # served by app.api.routes.web, for logged-in users
    )  # fmt: skip
    errors.install(app)
    app.include_router(api_router)
    app.include_router(web.router)
    app.include_router(viewer.router)
    app.include_router(viewer_proxy.router)
    app.include_router(foxglove_proxy.router)
    app.mount(web.DOCS_ASSETS, web.swagger_assets, name="docs-assets")
    app.mount("/web", web.WebFiles(), name="web")
    for path, files in web_libs.mounts():
        app.mount(path, files)
    app.add_middleware(RequestGate)  # before any body is read (app/api/request_gate.py)
    app.add_middleware(SecurityHeaders)  # added last: outermost, on every answer (the gate's too)
    return app
