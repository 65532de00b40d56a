"""`cuffguard serve`: the session server (FastAPI + uvicorn) on a data folder.

    cuffguard serve [--host 127.0.0.1] [--port 8000] [--data DIR] [--viewer-port 8081|off] [--fri-robot HOST[:PORT]]
                    [--ssl-certfile CERT --ssl-keyfile KEY] [--log-patient-name] [--foxglove-live]
                    [--foxglove-origins ORIGIN,...] [--dev]

Flags override the environment (CUFFGUARD_HOST, CUFFGUARD_PORT, CUFFGUARD_DATA; see app/core/config.py).
--port 0 binds any free port; the server prints the address it listens on ("cuffguard: serving on ...").
--ssl-certfile/--ssl-keyfile: HTTPS from uvicorn itself; a reverse proxy in front is the other way
(docker/Caddyfile; docs/security.md). No `server` header is sent.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import re
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from app.cli.common import UsageError


class RedactTokens(logging.Filter):
    """Hide ?token=... (WebSocket logins, the 3D view's page) in log lines: a bearer token must not end up in a
    log file. The token is replaced in the message and in each string argument, and the arguments keep their
    number and order: uvicorn's access formatter reads them by position (client, method, path, version, status)."""

    _pattern = re.compile(r"(token=)[^&\s\"']+")

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str) and "token=" in record.msg:
            record.msg = self._pattern.sub(r"\1[redacted]", record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(
                self._pattern.sub(r"\1[redacted]", a) if isinstance(a, str) and "token=" in a else a
                for a in record.args
            )
        elif isinstance(record.args, dict):
            record.args = {
                k: self._pattern.sub(r"\1[redacted]", a) if isinstance(a, str) and "token=" in a else a
                for k, a in record.args.items()
            }
        return True


def add_commands(sub: Any) -> None:
    p = sub.add_parser("serve", help="run the session server (REST API, OpenAPI docs at /docs)")
    p.add_argument("--host", default=None, help="bind address (default $CUFFGUARD_HOST or 127.0.0.1)")
    p.add_argument("--port", type=int, default=None, help="TCP port, 0 = any free (default $CUFFGUARD_PORT or 8000)")
    p.add_argument("--data", type=Path, default=None, help="data folder (default $CUFFGUARD_DATA or ./data)")
    p.add_argument(
        "--viewer-port",
        default=None,
        type=_viewer_port,
        help="port of the 3D strain-sphere view (viser), 0 = any free, off = none (default 8081)",
    )
    p.add_argument(
        "--fri-robot",
        default=None,
        metavar="HOST[:PORT]",
        help="offer sessions on a KUKA robot over FRI: its controller's address and the client's UDP port (default"
        " 30200; default $CUFFGUARD_FRI_ROBOT or none; docs/robot.md)",
    )
    p.add_argument(
        "--timezone", default=None, metavar="ZONE",
        help="the clinic's time zone for the times shown (IANA name, e.g. Europe/Amsterdam; default"
        " $CUFFGUARD_TIMEZONE or UTC); stored times stay UTC",
    )  # fmt: skip
    p.add_argument(
        "--log-patient-name", action="store_true", default=None,
        help="session logs name the patient by name (default $CUFFGUARD_LOG_PATIENT_NAME or by id: 'patient 12')",
    )  # fmt: skip
    p.add_argument(
        "--foxglove-live", action="store_true", default=None,
        help="serve each session live to Foxglove on a loopback port of its own, reached through"
        " /api/sessions/{id}/foxglove with the session's access rules (default $CUFFGUARD_FOXGLOVE_LIVE or off)",
    )  # fmt: skip
    p.add_argument(
        "--foxglove-origins", default=None, metavar="ORIGIN,...",
        help="the web origins, besides this server's own, whose pages may open that WebSocket: scheme://host[:port]"
        " or null, comma-separated, no wildcards or paths (default $CUFFGUARD_FOXGLOVE_ORIGINS or"
        " https://app.foxglove.dev, Foxglove's web app; docs/security.md)",
    )  # fmt: skip
    p.add_argument("--ssl-certfile", default=None, help="serve HTTPS with this certificate (PEM; docs/security.md)")
    p.add_argument("--ssl-keyfile", default=None, help="and its private key (PEM)")
    p.add_argument("--dev", action="store_true", help="development mode (accepts weak given secrets)")
    p.set_defaults(func=cmd_serve)


def _viewer_port(text: str) -> int | str:
    """A port number, or "off" (Settings turns it into no 3D view)."""
    if text.lower() == "off":
        return "off"
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port or 'off': {text!r}") from None


def cmd_serve(args: argparse.Namespace) -> int:
    import uvicorn

    from app.core.config import Settings
    from app.main import create_app

    if (args.ssl_certfile is None) != (args.ssl_keyfile is None):
        raise UsageError("--ssl-certfile and --ssl-keyfile go together (a certificate and its key)")
    try:
        settings = Settings.from_env(
            host=args.host, port=args.port, data_dir=args.data, environment="development" if args.dev else None,
            log_patient_name=args.log_patient_name, foxglove_live=args.foxglove_live,
            foxglove_origins=args.foxglove_origins,
            viewer_port=args.viewer_port, fri_robot=args.fri_robot, timezone=args.timezone,
        )  # fmt: skip
    except ValidationError as exc:
        first = exc.errors()[0]
        raise UsageError(f"{'.'.join(map(str, first['loc'])) or 'settings'}: {first['msg']}") from exc
    config = uvicorn.Config(
        create_app(settings), host=settings.host, port=settings.port, log_level="info", server_header=False,
        ssl_keyfile=args.ssl_keyfile, ssl_certfile=args.ssl_certfile,
    )  # fmt: skip
    for name in ("uvicorn.access", "uvicorn.error"):  # configured by uvicorn.Config: add the filter after it
        logging.getLogger(name).addFilter(RedactTokens())
    server = uvicorn.Server(config)
    asyncio.run(_serve(server))
    return 0


async def _serve(server: Any) -> None:
    """Run uvicorn, printing the bound address once it listens (the real port when --port 0)."""
    task = asyncio.create_task(server.serve())
    while not server.started and not task.done():
        await asyncio.sleep(0.05)
    if server.started:
        for s in server.servers:
            for sock in s.sockets:
                host, port = sock.getsockname()[:2]
                scheme = "https" if server.config.is_ssl else "http"
                print(f"cuffguard: serving on {scheme}://{host}:{port} (docs at /docs)", flush=True)
    await task
