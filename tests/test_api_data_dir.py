"""The data folder and the database are the server's user's only: created 0700 / 0600, an existing folder or file
open to others tightened (with a warning line), one of another user refused (issue 12, section 4)."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from app.core.config import Settings
from app.core.data_dir import DataFolderError
from app.main import start


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _settings(data: Path, tmp_path: Path) -> Settings:
    return Settings(data_dir=data, profiles_dir=tmp_path / "no-profiles", admin_password="a-long-enough-password")


def test_a_fresh_data_folder_and_database_are_private(tmp_path: Path) -> None:
    old = os.umask(0o022)  # the usual umask: what mkdir and SQLite would give others by default
    try:
        context = start(_settings(tmp_path / "data", tmp_path))
    finally:
        os.umask(old)
    context.close()
    data = tmp_path / "data"
    for folder in (data, data / "maps", data / "tmp", data / "sessions"):
        assert _mode(folder) == 0o700, folder
    for file in (data / "cuffguard.sqlite3", data / "secret_key"):
        assert _mode(file) == 0o600, file
    for extra in data.glob("cuffguard.sqlite3-*"):  # SQLite's WAL files take the database's mode
        assert _mode(extra) & 0o077 == 0, extra


def test_an_existing_folder_open_to_others_is_tightened_with_a_warning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = tmp_path / "data"
    context = start(_settings(data, tmp_path))
    context.close()
    os.chmod(data, 0o755)
    os.chmod(data / "maps", 0o777)
    os.chmod(data / "cuffguard.sqlite3", 0o644)
    capsys.readouterr()
    context = start(_settings(data, tmp_path))
    context.close()
    assert _mode(data) == 0o700 and _mode(data / "maps") == 0o700 and _mode(data / "cuffguard.sqlite3") == 0o600
    err = capsys.readouterr().err
    assert f"{data} was open to other users (mode 0755); tightened to 0700" in err
    assert "cuffguard.sqlite3 was open to other users (mode 0644); tightened to 0600" in err


@pytest.mark.skipif(os.geteuid() != 0, reason="giving a folder to another user needs root")
def test_a_folder_of_another_user_is_refused(tmp_path: Path) -> None:
    data = tmp_path / "data"
    data.mkdir(mode=0o700)
    os.chown(data, 65534, 65534)  # nobody
    with pytest.raises(DataFolderError, match="belongs to user id 65534, not to the server's user"):
        start(_settings(data, tmp_path))
    assert not (data / "cuffguard.sqlite3").exists()  # nothing was written into it
