"""`cuffguard robot register` as a user runs it on the stand-in: the fit finds the simulated shoulder seated away
from the profile's, --accept-into writes it into a profile (and only a good fit), bad input exits 2 before any
session runs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from app.cli import main

DEMO = Path(__file__).resolve().parents[1] / "profiles" / "demo"
OFFSET_M = [0.03, -0.04, 0.02]


def test_register_accepts_a_good_fit_into_the_profile(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "patient.json"
    shutil.copy(DEMO / "patient.json", target)
    before = json.loads(target.read_text())
    args = ["robot", "register", "--profile", "demo", "--duration", "20", "--fast", "--rate", "200", "--sim-offset",
            *map(str, OFFSET_M), "--log", str(tmp_path / "r.mcap"), "--accept-into", str(target)]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "GOOD" in out and f"accepted into {target}" in out
    after = json.loads(target.read_text())
    true_shoulder = np.array(before["p_base_shoulder_m"]) + OFFSET_M
    assert np.linalg.norm(np.array(after["p_base_shoulder_m"]) - true_shoulder) <= 0.01
    assert after["upper_arm_length_m"] == before["upper_arm_length_m"]  # only with --accept-length
    record = after.pop("shoulder_registration")
    assert record["previous_p_base_shoulder_m"] == before["p_base_shoulder_m"] and record["verdict"] == "good"
    assert Path(record["log"]) == (tmp_path / "r.mcap").resolve()
    assert {k: v for k, v in after.items() if k != "p_base_shoulder_m"} == {
        k: v for k, v in before.items() if k != "p_base_shoulder_m"
    }
    # the same log fitted again (as after a session on the robot): the same centre
    again = tmp_path / "again.json"
    shutil.copy(DEMO / "patient.json", again)
    assert main(["robot", "register", "--from-log", str(tmp_path / "r.mcap"), "--accept-into", str(again)]) == 0
    assert json.loads(again.read_text())["p_base_shoulder_m"] == json.loads(target.read_text())["p_base_shoulder_m"]


def test_register_from_a_log_that_is_no_registration(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = tmp_path / "guided.mcap"
    args = ["session", "run", "--scenario", "passive", "--duration", "0.5", "--rate", "200", "--fast", "--quiet",
            "--log", str(log)]  # fmt: skip
    assert main(args) == 0
    assert main(["robot", "register", "--from-log", str(log)]) == 2
    assert "is no registration log" in capsys.readouterr().err


def test_register_without_motion_accepts_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "patient.json"
    shutil.copy(DEMO / "patient.json", target)
    before = target.read_bytes()
    args = ["robot", "register", "--scenario", "passive", "--duration", "1", "--fast", "--rate", "200",
            "--log", str(tmp_path / "r.mcap"), "--accept-into", str(target)]  # fmt: skip
    assert main(args) == 1
    out = capsys.readouterr().out
    assert "no shoulder fit: too little motion" in out and "not accepted" in out
    assert target.read_bytes() == before


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--accept-length"], "--accept-length needs --accept-into"),
        (["--accept-into", "missing.json"], "--accept-into missing.json"),
        (["--profile", "nobody"], "no profile 'nobody'"),
    ],
)
def test_register_refuses_bad_input_before_running(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    log = tmp_path / "r.mcap"
    assert main(["robot", "register", "--fast", "--log", str(log), *extra]) == 2
    assert message in capsys.readouterr().err and not log.exists()
