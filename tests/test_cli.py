"""The command line as a user runs it: the demo writes its figures and zones, map files are described and
converted, zones and references are computed, and bad input exits with status 2 and one clear line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.cli import main
from controller.maps import StrainMapSet
from controller.zones import ZoneSet

REPO = Path(__file__).resolve().parents[1]
DEMO_MAPS = REPO / "profiles" / "demo" / "strainmaps.npz"


def test_demo_writes_figures_and_zones(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path), "--ar", "-90", "0", "90"]) == 0
    out = capsys.readouterr().out
    assert "(opensim)" in out and "covered" in out
    for name in ("zones-mvee.png", "zones-tight.png", "zones-mvee.json", "zones-tight.json"):
        assert (tmp_path / name).stat().st_size > 0
    assert (tmp_path / "zones-mvee.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    zones = ZoneSet.load(tmp_path / "zones-mvee.json")
    assert len(zones) == len(StrainMapSet.load(DEMO_MAPS).ar)


def test_zones_and_reference_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "z.json"
    assert main(["zones", str(DEMO_MAPS), "--tendon", "infraspinatus=3", "--out", str(out)]) == 0
    assert ZoneSet.load(out).threshold == {"infraspinatus": 3.0}
    capsys.readouterr()
    assert main(["reference", str(out), "10", "60", "40"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert len(result["reference_deg"]) == 3 and np.all(np.isfinite(result["reference_deg"]))


def test_maps_info_and_import_baton(baton_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "baton.npz"
    assert main(["maps", "import-baton", str(baton_dir / "strain_maps"), "--out", str(target)]) == 0
    capsys.readouterr()
    assert main(["maps", "info", str(target), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["grid_deg"]["ar"] == {"start": -90.0, "stop": 98.0, "step": 4.0, "n": 48}
    assert info["meta"]["source"] == "baton"


@pytest.mark.parametrize(
    "argv",
    [
        ["maps", "info", "/nonexistent/maps.npz"],
        ["zones", str(DEMO_MAPS), "--tendon", "deltoid=2"],
        ["zones", str(DEMO_MAPS), "--tendon", "supraspinatus"],
        ["zones", str(DEMO_MAPS), "--threshold", "-1"],
    ],
)
def test_bad_input_exits_2_with_one_line(argv: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("cuffguard: error:")


def test_nan_on_the_command_line_is_refused() -> None:
    run = subprocess.run(
        [sys.executable, "-m", "app.cli", "zones", str(DEMO_MAPS), "--threshold", "nan"],
        capture_output=True,
        text=True,
        cwd=REPO,
    )
    assert run.returncode == 2 and "not finite" in run.stderr


def test_help_lists_the_commands() -> None:
    run = subprocess.run([sys.executable, "-m", "app.cli", "--help"], capture_output=True, text=True, cwd=REPO)
    assert run.returncode == 0
    for command in ("demo", "maps", "zones", "reference"):
        assert command in run.stdout
