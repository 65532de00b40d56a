"""The command line's messages where a user first meets them: a log cut before its first chunk, a mode without
its held angle, a figure for a folder that does not exist, output piped into `head`, and the length of a session
with its hold."""

from __future__ import annotations

import io
import re
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.writer import Writer

from app.cli import main

REPO = Path(__file__).resolve().parents[1]
DEMO_MAPS = REPO / "profiles" / "demo" / "strainmaps.npz"


def log_cut_in_its_first_chunk(path: Path) -> None:
    """An MCAP log as the session's writer starts one (header, session metadata outside any chunk), cut inside
    its first chunk (the channel and its messages are in it): a writer killed in its first second."""
    buf = io.BytesIO()
    writer = Writer(buf)
    writer.start(profile="", library="test")
    writer.add_metadata("session", {"profile": "demo"})
    before_chunk = len(buf.getvalue())
    schema = writer.register_schema("s", "jsonschema", b"{}")
    channel = writer.register_channel("/safety", "json", schema)
    for i in range(100):
        writer.add_message(channel, i, b'{"unsafe": false}', i)
    writer.finish()
    path.write_bytes(buf.getvalue()[: before_chunk + 60])


@pytest.mark.parametrize("command", ["summary", "repair"])
def test_a_log_cut_before_its_first_chunk_says_so(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "cut.mcap"
    log_cut_in_its_first_chunk(log)
    assert main(["log", command, str(log)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"cuffguard: error: {log} is cut short (")
    assert "before its first complete chunk" in err and "no channel and no message" in err
    if command == "summary":  # and not to try the repair, which needs a complete chunk
        assert "`cuffguard log repair` cannot recover it" in err
    else:
        assert "nothing to recover" in err
        assert list(tmp_path.iterdir()) == [log]  # no empty copy left


@pytest.mark.parametrize(
    ("content", "message"),
    [(b"", "is empty, not an MCAP session log"), (b"hello, not a log", "does not start with the MCAP magic")],
)
def test_a_file_that_is_no_mcap_log_says_why(
    content: bytes, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "x.mcap"
    log.write_bytes(content)
    assert main(["log", "summary", str(log)]) == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize(
    ("flags", "needed"),
    [
        (["--mode", "fixed_ar"], "--mode fixed_ar holds AR at a set angle: give --mode-ar (deg)"),
        (["--mode", "fixed_position", "--mode-pe", "60"], "give --mode-se (deg)"),
        (["--mode", "fixed_position"], "give --mode-pe and --mode-se (deg)"),
    ],
)
def test_a_mode_without_its_held_angle_names_the_flag(
    flags: list[str], needed: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "s.mcap"
    assert main(["session", "run", *flags, "--fast", "--quiet", "--log", str(log)]) == 2
    err = capsys.readouterr().err.strip()
    assert needed in err and ": :" not in err and "error: :" not in err
    assert not log.exists()


def test_a_figure_for_a_missing_folder_names_the_path_given(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "no-such-folder" / "x.png"
    assert main(["log", "plot", str(REPO / "tests" / "data" / "session_log_json_v0.mcap"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"cuffguard: error: --out {out}: the folder {out.parent} does not exist"


@pytest.mark.parametrize("argv", [["--help"], ["maps", "info", str(DEMO_MAPS)]])
def test_output_into_a_closed_pipe_ends_quietly(argv: list[str]) -> None:
    """`cuffguard ... | head -1`: the reader is gone before the command writes (head has read its line)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "app.cli", *argv], cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # long before the interpreter has started and imported the command
    err = proc.stderr.read().decode()
    # 141: as if killed by SIGPIPE, what a shell expects from `cmd | head`; argparse's help drops a write error
    # itself, so --help may end 0
    assert proc.wait(timeout=120) in ((0, 141) if "--help" in argv else (141,))
    assert err == ""  # no "[Errno 32] Broken pipe", no traceback


def test_session_run_reports_its_duration_and_the_hold_apart(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "s.mcap"
    args = ["session", "run", "--scenario", "passive", "--duration", "0.5", "--rate", "200", "--fast", "--quiet",
            "--log", str(log)]  # fmt: skip
    assert main(args) == 0
    out = capsys.readouterr().out
    assert re.search(r"session ended \(duration\): 301 ticks, 0\.50 s, then a 1\.00 s hold, 0 deadline misses", out), (
        out
    )
