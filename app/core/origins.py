"""Web origins a setting may name (Settings.foxglove_origins): what a browser sends in its Origin header.

An origin is scheme://host[:port] (RFC 6454), compared as browsers serialize it: lower case, without the scheme's
default port. Also accepted: `file://` and the literal `null`, which some desktop apps (Electron pages loaded from
files) send. Never a wildcard, a path, a query or a user name: each origin is listed as it is.
"""

from __future__ import annotations

import re

FOXGLOVE_WEB_APP = "https://app.foxglove.dev"  # the Origin of the pages of Foxglove's web app
NULL = "null"
DEFAULT_PORTS = {"http": 80, "https": 443}
_ORIGIN = re.compile(r"^(?P<scheme>[a-z][a-z0-9+.-]*)://(?P<rest>.*)$")
_LABEL = r"[a-z0-9](?:[a-z0-9-]*[a-z0-9])?"
_HOST_PORT = re.compile(rf"^(?P<host>\[[0-9a-f:.]+\]|{_LABEL}(?:\.{_LABEL})*)(?::(?P<port>[0-9]{{1,5}}))?$")
EXAMPLE = "scheme://host[:port] (https://app.foxglove.dev, https://viewer.clinic.example:8443) or null"


def parse_origin(text: str) -> str:
    """The origin `text` names, as a browser sends it (lower case, no default port); ValueError saying why not."""
    entry = text.strip()
    lowered = entry.lower()
    if not entry:
        raise ValueError(f"an empty origin: list {EXAMPLE}, separated by commas")
    if lowered == NULL:
        return NULL
    if "*" in entry:
        raise ValueError(f"{entry!r}: no wildcards; list each origin as {EXAMPLE}")
    match = _ORIGIN.match(lowered)
    if match is None:
        raise ValueError(f"{entry!r} is not an origin: {EXAMPLE}")
    scheme, rest = match["scheme"], match["rest"]
    if scheme == "file" and rest in ("", "/"):
        return "file://"
    bare = re.split(r"[/?#]", rest, maxsplit=1)[0]
    if bare != rest:
        raise ValueError(f"{entry!r}: an origin has no path, query or fragment; write {scheme}://{bare}")
    if "@" in rest:
        raise ValueError(f"{entry!r}: an origin has no user name; write {scheme}://{rest.rsplit('@', 1)[1]}")
    host_port = _HOST_PORT.match(rest)
    if host_port is None:
        raise ValueError(f"{entry!r}: {rest!r} is not a host name or address with an optional :port")
    host, port = host_port["host"], host_port["port"]
    if port is None:
        return f"{scheme}://{host}"
    number = int(port)
    if not 1 <= number <= 65535:
        raise ValueError(f"{entry!r}: the port must be 1..65535, not {number}")
    return f"{scheme}://{host}" if DEFAULT_PORTS.get(scheme) == number else f"{scheme}://{host}:{number}"


def parse_origins(value: str | list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """The origins of a comma-separated list (or of a sequence), each checked by parse_origin, duplicates once."""
    entries = value.split(",") if isinstance(value, str) else list(value)
    return tuple(dict.fromkeys(parse_origin(entry) for entry in entries))
