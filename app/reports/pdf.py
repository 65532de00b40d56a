"""A report as a PDF (ReportLab's platypus: paragraphs, tables and the charts as images, A4)."""

from __future__ import annotations

import io
from html import escape

from reportlab.lib import colors
from reportlab.lib.pagesizes import A4
from reportlab.lib.styles import getSampleStyleSheet
from reportlab.lib.units import mm
from reportlab.lib.utils import ImageReader
from reportlab.platypus import Image, Paragraph, SimpleDocTemplate, Spacer, Table, TableStyle

from app.reports.content import ReportContent

WIDTH = A4[0] - 36 * mm  # the text width between the margins


def render_pdf(report: ReportContent) -> bytes:
    styles = getSampleStyleSheet()
    body, small = styles["BodyText"], styles["BodyText"].clone("small", fontSize=7.5, leading=9)
    # Paragraph takes ReportLab's mini-markup: every text from the store is escaped
    story: list = [Paragraph(escape(report.title), styles["Title"])]
    for heading, rows in report.sections:
        story += [Paragraph(escape(heading), styles["Heading2"])]
        table = Table(
            [[Paragraph(f"<b>{escape(k)}</b>", body), Paragraph(escape(v), body)] for k, v in rows],
            colWidths=[45 * mm, WIDTH - 45 * mm],
        )
        table.setStyle(
            TableStyle([("VALIGN", (0, 0), (-1, -1), "TOP"), ("LINEBELOW", (0, 0), (-1, -1), 0.25, colors.grey)])
        )
        story.append(table)
    for heading, header, cells in report.tables:
        story += [Paragraph(escape(heading), styles["Heading2"])]
        data = [[Paragraph(f"<b>{escape(h)}</b>", small) for h in header]]
        data += [[Paragraph(escape(c), small) for c in row] for row in cells]
        table = Table(data, repeatRows=1)
        table.setStyle(TableStyle([("GRID", (0, 0), (-1, -1), 0.25, colors.grey), ("VALIGN", (0, 0), (-1, -1), "TOP")]))
        story.append(table)
    for chart in report.charts:
        reader = ImageReader(io.BytesIO(chart.png))
        w, h = reader.getSize()
        scale = min(WIDTH / w, 200 * mm / h)
        story += [
            Spacer(1, 4 * mm),
            Image(io.BytesIO(chart.png), width=w * scale, height=h * scale),
            Paragraph(escape(chart.caption), small),
        ]
    story += [
        Spacer(1, 6 * mm),
        Paragraph(escape(f"Signed by {report.signed_by} on {report.signed_at_text}."), body),
        Paragraph(escape(f"Content digest (SHA-256): {report.digest}"), small),
        Paragraph(
            "cuffguard: the figures come from the session logs; the strain maps are model estimates, not measurements.",
            small,
        ),
    ]
    out = io.BytesIO()
    doc = SimpleDocTemplate(
        out,
        pagesize=A4,
        title=report.title,
        author=report.signed_by,
        creator="cuffguard",
        leftMargin=18 * mm,
        rightMargin=18 * mm,
        topMargin=16 * mm,
        bottomMargin=16 * mm,
    )
    doc.build(story)
    return out.getvalue()
