"""Reports of a session and of a course of sessions, as HTML and PDF, from real sessions on a real server."""

from __future__ import annotations

import io
import re

import httpx
import pytest
from api_server import DEMO_MAPS, ServerProcess, login, patient_body
from pypdf import PdfReader
from test_api_progress import run_session

pytest_plugins = ("conftest_api",)


@pytest.fixture(scope="module")
def treated(api: httpx.Client) -> tuple[int, int, int]:
    """(patient id, first session, second session): a patient whose name is markup, with the demo maps, at 2.4 %,
    and two sessions of 3 s that ended. Both reports read the same sessions (each takes 10 to 20 s to run)."""
    made = api.post("/api/patients", json=patient_body(name="Ann <script>alert(1)</script> Example")).json()
    pid = int(made["id"])
    with open(DEMO_MAPS, "rb") as f:
        assert api.post(f"/api/patients/{pid}/maps", files={"file": ("demo.npz", f)}).status_code == 201
    assert api.put(f"/api/patients/{pid}/threshold", json={"overall_percent": 2.4}).status_code == 200
    return pid, run_session(api, pid), run_session(api, pid)


def test_a_session_report_has_the_patient_the_plan_the_figures_and_a_signature(
    api: httpx.Client, treated: tuple[int, int, int]
) -> None:
    _, sid, _ = treated
    html = api.get(f"/api/sessions/{sid}/report")
    assert html.status_code == 200 and html.headers["content-type"].startswith("text/html")
    text = html.text
    assert "<script>alert(1)</script>" not in text and "Ann &lt;script&gt;alert(1)&lt;/script&gt; Example" in text
    for words in ("Plan", "Figures", "Time guided", "Peak strain", "supraspinatus", "Signed by clinician (clinician)"):
        assert words in text, words
    assert re.search(r"Content digest \(SHA-256\): [0-9a-f]{64}", text)
    assert 'src="data:image/png;base64,' in text  # the session's chart
    assert "<script" not in text.replace("&lt;script", "")  # nothing runs in a report
    pdf = api.get(f"/api/sessions/{sid}/report", params={"format": "pdf"})
    assert pdf.status_code == 200 and pdf.headers["content-type"] == "application/pdf"
    reader = PdfReader(io.BytesIO(pdf.content))
    pdf_text = "\n".join(page.extract_text() for page in reader.pages)
    assert "Ann <script>alert(1)</script> Example" in pdf_text and "Signed by clinician" in pdf_text
    assert "Time guided" in pdf_text and len(reader.pages[-1].images) + len(reader.pages[0].images) >= 1
    assert reader.metadata is not None and reader.metadata.author == "clinician (clinician)"


def test_a_course_report_lists_the_sessions_with_the_progress_chart(
    server: ServerProcess, api: httpx.Client, treated: tuple[int, int, int]
) -> None:
    pid, first, second = treated
    html = api.get(f"/api/patients/{pid}/report").text
    assert "2 sessions" in html and f"<td>{first}</td>" in html and f"<td>{second}</td>" in html
    assert 'src="data:image/png;base64,' in html
    pdf = api.get(f"/api/patients/{pid}/report", params={"format": "pdf"})
    assert pdf.content.startswith(b"%PDF-") and b"%%EOF" in pdf.content[-64:]
    with login(server.url, "clinician") as other:
        assert other.get(f"/api/patients/{pid}/report").status_code == 200
    made = api.post("/api/users", json={"username": "report-patient", "password": "a-long-patient-passphrase-9",
                                        "role": "patient", "patient_id": 1})  # fmt: skip
    assert made.status_code in (201, 409), made.text
    with login(server.url, "report-patient", "a-long-patient-passphrase-9") as own:
        assert own.get(f"/api/patients/{pid}/report").status_code == 403
        assert own.get(f"/api/sessions/{first}/report").status_code == 403
