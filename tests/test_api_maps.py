"""Strain maps and zones over the REST API: import (validated), list, download, delete; zone preview JSON + PNG."""

from __future__ import annotations

import io
from typing import Any

import httpx
import numpy as np
import pytest
from api_server import DEMO_MAPS, ServerProcess

pytest_plugins = ("conftest_api",)


def _stored_files(server: ServerProcess) -> set[str]:
    return {p.name for p in (server.data_dir / "maps").iterdir()}


def test_import_list_download_delete(api: httpx.Client, server: ServerProcess, patient: dict[str, object]) -> None:
    url = f"/api/patients/{patient['id']}/maps"
    with open(DEMO_MAPS, "rb") as f:
        r = api.post(url, files={"file": ("../../etc/passwd", f)})
    assert r.status_code == 201, r.text
    record = r.json()
    assert record["label"] == "passwd" and record["size_bytes"] == DEMO_MAPS.stat().st_size
    assert record["grid"]["ar"]["step_deg"] == 4.0 and record["levels"][0]["activation"] == 0.0
    assert api.get(url).json() == [record]
    assert api.get(f"{url}/{record['id']}").json() == record
    download = api.get(f"{url}/{record['id']}/file")
    assert download.status_code == 200 and download.content == DEMO_MAPS.read_bytes()
    assert download.headers["content-type"] == "application/octet-stream"
    assert api.delete(f"{url}/{record['id']}").status_code == 204
    assert api.get(url).json() == []
    assert api.get(f"{url}/{record['id']}").status_code == 404


def test_bad_map_file_gets_422_and_stores_nothing(
    api: httpx.Client, server: ServerProcess, patient: dict[str, object]
) -> None:
    url = f"/api/patients/{patient['id']}/maps"
    before = _stored_files(server)
    buf = io.BytesIO()
    np.savez(buf, strain=np.zeros((2, 2)))
    for name, content in [("junk.npz", b"not a zip"), ("empty.npz", b""), ("foreign.npz", buf.getvalue())]:
        r = api.post(url, files={"file": (name, content)})
        assert r.status_code == 422, (name, r.text)
        assert r.json()["detail"][0]["loc"] == ["body", "file"]
        assert "strain-map file" in r.json()["detail"][0]["msg"]
    assert api.post(url).status_code == 422  # no file at all
    assert api.get(url).json() == []
    assert _stored_files(server) == before
    assert list((server.data_dir / "tmp").iterdir()) == []


def test_zone_preview_json_and_png(
    api: httpx.Client, patient_with_maps: tuple[dict[str, object], dict[str, object]]
) -> None:
    patient, maps = patient_with_maps
    url = f"/api/patients/{patient['id']}/zones"
    assert api.get(url).status_code == 422  # the patient has no threshold yet and none is given
    r = api.get(url, params={"threshold": 2.4})
    assert r.status_code == 200, r.text
    preview = r.json()
    assert preview["map_id"] == maps["id"] and preview["method"] == "mvee" and preview["safe_pose_left"]
    assert len(preview["maps"]) == maps["grid"]["ar"]["count"] and preview["zone_count"] > 0
    some = next(m for m in preview["maps"] if m["zones"])
    assert set(some["zones"][0]) == {"center", "A"}
    tight = api.get(url, params={"threshold": 2.4, "method": "tight"}).json()
    assert tight["zone_count"] >= preview["zone_count"]
    lower = api.get(url, params={"threshold": 1.0}).json()
    assert lower["zone_count"] != preview["zone_count"]
    png = api.get(f"{url}.png", params={"threshold": 2.4, "ar": -30})
    assert png.status_code == 200 and png.headers["content-type"] == "image/png"
    assert png.content.startswith(b"\x89PNG\r\n\x1a\n")
    for bad in ({"threshold": 0}, {"threshold": 101}, {"method": "round"}, {"map_id": 999999}, {"threshold": "nan"}):
        assert api.get(url, params={"threshold": 2.4, **bad}).status_code in (404, 422), bad
    assert api.get(f"{url}.png", params={"threshold": 2.4, "ar": 200}).status_code == 422


def test_zone_preview_respects_range_of_motion(
    api: httpx.Client, patient_with_maps: tuple[dict[str, object], dict[str, object]]
) -> None:
    patient, _maps = patient_with_maps
    rom = {"ar_deg": {"low": -10.0, "high": 10.0}, "pe_deg": {"low": 0.0, "high": 120.0}}
    assert api.patch(f"/api/patients/{patient['id']}", json={"range_of_motion": rom}).status_code == 200
    preview = api.get(f"/api/patients/{patient['id']}/zones", params={"threshold": 2.4}).json()
    ars = [m["ar_deg"] for m in preview["maps"]]
    assert ars[0] <= -10.0 and ars[-1] >= 10.0 and len(ars) <= 8  # the reachable maps and their neighbours
    assert preview["range_of_motion"]["pe_deg"] == {"low": 0.0, "high": 120.0}
    tiny = api.get(f"/api/patients/{patient['id']}/zones", params={"threshold": 0.5}).json()  # the lowest allowed
    assert tiny["safe_pose_left"] is False and "no safe pose" in tiny["warning"]


def _safe_share(preview: dict[str, Any], grid: dict[str, Any]) -> float:
    """The percent of the preview's maps' grid poses in its range of motion that lie in none of their zones."""
    rom = preview["range_of_motion"]
    axis = {a: [grid[a]["first_deg"] + k * grid[a]["step_deg"] for k in range(grid[a]["count"])] for a in ("pe", "se")}
    (pe_lo, pe_hi), (se_lo, se_hi) = ((rom[f"{a}_deg"]["low"], rom[f"{a}_deg"]["high"]) for a in ("pe", "se"))
    poses = [(pe, se) for pe in axis["pe"] for se in axis["se"] if pe_lo <= pe <= pe_hi and se_lo <= se <= se_hi]
    safe = 0
    for m in preview["maps"]:
        zones = [(np.array(z["center"]), np.array(z["A"])) for z in m["zones"]]
        safe += sum(all((d := np.array(p) - c) @ a @ d >= 1.0 for c, a in zones) for p in poses)
    return 100.0 * safe / (len(poses) * len(preview["maps"]))


def test_zone_preview_says_the_safe_share_and_warns_when_little_is_safe(
    api: httpx.Client, patient_with_maps: tuple[dict[str, Any], dict[str, Any]]
) -> None:
    """At 0.5 % (nearly) every grid pose of the demo maps is in a zone, yet safe_pose_left was true and nothing warned;
    sessions there guided the arm 60-100 deg. Below 25 % of the range of motion safe, the preview warns."""
    patient, maps = patient_with_maps
    url = f"/api/patients/{patient['id']}/zones"
    shares = {}
    for threshold in (0.5, 1.0, 1.5, 2.4):
        preview = api.get(url, params={"threshold": threshold}).json()
        shares[threshold] = preview["safe_share_percent"]
        assert preview["safe_share_percent"] == pytest.approx(_safe_share(preview, maps["grid"]), abs=1e-9)
        if preview["safe_share_percent"] < 25.0:
            text = preview["little_safe_warning"]
            assert f"only {preview['safe_share_percent']:.0f} % of the range of motion is safe" in text, text
            assert "the robot would guide the arm over long distances" in text and "check the threshold" in text
        else:
            assert preview["little_safe_warning"] is None
    assert shares[0.5] < 1.0 and shares[1.0] < 25.0 < shares[1.5] < shares[2.4], shares  # the demo maps
    low = api.get(url, params={"threshold": 0.5}).json()
    assert low["safe_pose_left"] and low["little_safe_warning"]  # what the reviewer saw: a safe pose, yet little room
