"""A session that takes commands starts its zone helper before the robot and its first tick, and waits for it:
started beside the loop, the helper's spawn stalled the first ticks (5-45 ms) and real-time sessions started from
the server ended in the deadline safe state within 60 ms (8 of 34 on a loaded machine)."""

from __future__ import annotations

import json
import multiprocessing as mp
import socket
from pathlib import Path
from typing import Any

import pytest

import controller.control.session as session_module
from controller.control.channel import new_key
from controller.control.config import PatientPlacement, SessionConfig
from controller.control.session import run_session
from controller.control.zone_swap import ZoneSwapper
from controller.maps import StrainMapSet

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "profiles" / "demo"
PROFILE = json.loads((DEMO / "patient.json").read_text())


def test_warm_with_a_wait_returns_once_the_helper_has_started() -> None:
    swapper = ZoneSwapper(StrainMapSet.load(DEMO / "strainmaps.npz"), "mvee")
    try:
        assert swapper.warm(wait_s=60.0)
        assert swapper._warmed is not None and swapper._warmed.done()
        assert len(mp.active_children()) >= 1
    finally:
        swapper.close()
    closed = ZoneSwapper(StrainMapSet.load(DEMO / "strainmaps.npz"), "mvee")
    closed.close()
    assert not closed.warm(wait_s=1.0)  # a closed swapper starts no helper


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize("takes_commands", [True, False])
def test_the_helper_is_up_before_the_robot_when_the_session_takes_commands(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, takes_commands: bool
) -> None:
    seen: dict[str, Any] = {}
    real_make_backend = session_module.make_backend

    def make_backend(config: SessionConfig, *args: Any) -> Any:  # the real backend, with a look around first
        seen["children"] = [p.name for p in mp.active_children()]
        return real_make_backend(config, *args)

    monkeypatch.setattr(session_module, "make_backend", make_backend)
    cfg = SessionConfig.model_validate(
        {
            "patient": PatientPlacement.from_profile(PROFILE, name="demo"),
            "maps_path": DEMO / "strainmaps.npz",
            "scenario": "passive",
            "duration_s": 0.2,
            "realtime": False,
            "log_path": tmp_path / "session.mcap",
            "hold_s": 0.1,
            "command_port": _free_udp_port() if takes_commands else None,
        }
    )
    outcome = run_session(cfg, key=new_key() if takes_commands else None)
    assert not outcome.safe_state, outcome.reason
    # before the robot: the helper (and nothing else: the log writer starts after it) exactly when needed
    assert len(seen["children"]) == (1 if takes_commands else 0), seen
