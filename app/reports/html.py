"""A report as a printable HTML page: Jinja2 (autoescaped), the charts inline as PNG data, the style a file of the
server's (/web/report.css: the pages' Content-Security-Policy allows no inline style)."""

from __future__ import annotations

import base64
from functools import cache

from jinja2 import Environment, PackageLoader, select_autoescape

from app.reports.content import ReportContent


@cache
def _environment() -> Environment:
    return Environment(loader=PackageLoader("app.reports", "templates"), autoescape=select_autoescape(["html"]))


def render_html(report: ReportContent, server_url: str = "/") -> str:
    """The page; server_url (the server's own, ending in /) makes the stylesheet's address absolute, so that the
    page also shows styled when the dashboard opens it from a blob: URL (whose relative addresses resolve nowhere)."""
    charts = [{"caption": c.caption, "data": base64.b64encode(c.png).decode()} for c in report.charts]
    stylesheet = f"{server_url}web/report.css"
    return _environment().get_template("report.html").render(report=report, charts=charts, stylesheet=stylesheet)
