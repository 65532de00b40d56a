"""A session that takes commands starts its zone helper before the robot and its first tick, and waits for it:
started beside the loop, the helper's spawn stalled the first ticks (5-45 ms) and real-time sessions started from
the server ended in the deadline safe state within 60 ms (8 of 34 on a loaded machine)."""

from __future__ import annotations

import multiprocessing as mp
import socket
from pathlib import Path
from typing import Any

import pytest
from test_control_session import config as session_config

import controller.control.session as session_module
from controller.control.channel import new_key
from controller.control.session import run_session
from controller.control.zone_swap import ZoneSwapper
from controller.maps import StrainMapSet

REPO = Path(__file__).resolve().parents[1]
DEMO = REPO / "profiles" / "demo"


def test_warm_with_a_wait_returns_once_the_helper_has_started() -> None:
    swapper = ZoneSwapper(StrainMapSet.load(DEMO / "strainmaps.npz"), "mvee")
    try:
        swapper.warm()
        assert swapper.wait_warm(60.0)
        assert swapper._warmed is not None and swapper._warmed.done()
        assert len(mp.active_children()) >= 1
    finally:
        swapper.close()
    closed = ZoneSwapper(StrainMapSet.load(DEMO / "strainmaps.npz"), "mvee")
    closed.close()
    closed.warm()
    assert not closed.wait_warm(1.0)  # a closed swapper starts no helper
    assert not ZoneSwapper(StrainMapSet.load(DEMO / "strainmaps.npz"), "mvee").wait_warm(0.1)  # none warmed


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize("takes_commands", [True, False])
def test_the_helper_is_up_before_the_first_tick_when_the_session_takes_commands(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, takes_commands: bool
) -> None:
    seen: dict[str, Any] = {}
    made: list[ZoneSwapper] = []

    class Swapper(ZoneSwapper):  # the real one, remembered so that the first tick can look at it
        def __init__(self, *args: Any) -> None:
            super().__init__(*args)
            made.append(self)

    def zone_swap_ready() -> bool:
        return bool(made) and made[0]._warmed is not None and made[0]._warmed.done()

    monkeypatch.setattr(session_module, "ZoneSwapper", Swapper)

    def on_tick(t_s: float, result: Any) -> None:
        if "children" not in seen:  # the first tick: the helper (and the log writer) already running
            seen["children"] = [p.name for p in mp.active_children()]
            seen["warmed"] = zone_swap_ready()

    cfg = session_config(
        tmp_path,
        scenario="passive",
        duration_s=0.2,
        hold_s=0.1,
        command_port=_free_udp_port() if takes_commands else None,
    )
    outcome = run_session(cfg, on_tick=on_tick, key=new_key() if takes_commands else None)
    assert not outcome.safe_state, outcome.reason
    # the log writer, and the zone helper exactly when the session takes commands, started and ready
    assert len(seen["children"]) == (2 if takes_commands else 1), seen
    assert seen["warmed"] == takes_commands, seen
