"""The data folder, readable by the server's own user only.

DATA holds the store (patients' records), their strain maps and session logs, the token secret and the
sessions' keys: nobody but the account the server runs under may read it. prepare_data_dir() creates DATA and
its folders (maps, tmp, sessions) mode 0700 and the database file (and SQLite's -wal and -shm files beside it,
which SQLite creates with the database's mode) 0600.

An existing folder or file that others may read or write (group or other bits set) is tightened to 0700 / 0600,
and a warning line says so (what was open, for how long is unknown: rotate the token secret if others had a
login on the machine). It is tightened rather than refused because the folder is the server's own (it created
it, or an older version did, with the umask of the day) and the fix is unambiguous; refusing would keep a
clinic's server from starting for something it can put right itself. A folder or file owned by another user
is refused (DataFolderError): its owner can change it under the server, and the server cannot tighten it.
"""

from __future__ import annotations

import os
import stat
import sys
from pathlib import Path

FOLDER_MODE = 0o700
FILE_MODE = 0o600
DB_COMPANIONS = ("-wal", "-shm")  # SQLite's files beside the database in WAL mode


class DataFolderError(RuntimeError):
    """The data folder cannot be made private to the server's user (owned by another user, or not a folder)."""


def _owned(path: Path, st: os.stat_result) -> None:
    if st.st_uid != os.geteuid():
        raise DataFolderError(
            f"{path} belongs to user id {st.st_uid}, not to the server's user (id {os.geteuid()}); run the server "
            "as the folder's owner, or give it a data folder of its own (--data DIR)"
        )


def _tighten(path: Path, mode: int) -> None:
    """chmod path to `mode` if it grants more; a warning line if it did."""
    st = path.lstat()
    if stat.S_ISLNK(st.st_mode):
        st = path.stat()
    _owned(path, st)
    old = stat.S_IMODE(st.st_mode)
    if old & 0o077:
        new = (old & 0o700) | (mode & 0o700)
        os.chmod(path, new)
        print(
            f"cuffguard: warning: {path} was open to other users (mode {old:04o}); tightened to {new:04o} (if"
            " others had a login here, rotate the token secret: delete DATA/secret_key and restart)",
            file=sys.stderr,
            flush=True,
        )


def private_folder(path: Path) -> None:
    """path as a folder only its owner, the server's user, can enter: created 0700, tightened if wider."""
    path.mkdir(mode=FOLDER_MODE, parents=True, exist_ok=True)
    if not path.is_dir():
        raise DataFolderError(f"{path} is not a folder")
    _tighten(path, FOLDER_MODE)


def private_file(path: Path) -> None:
    """path as a file only its owner can read: created empty 0600 if absent, tightened if wider."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, FILE_MODE)
    except FileExistsError:
        _tighten(path, FILE_MODE)
    else:
        os.close(fd)


def prepare_data_dir(data_dir: Path, folders: tuple[Path, ...], db_path: Path) -> None:
    """DATA and `folders` 0700, the database `db_path` (created empty if new) and its WAL files 0600.
    DataFolderError if one belongs to another user."""
    private_folder(data_dir)
    for folder in folders:
        private_folder(folder)
    private_file(db_path)
    for suffix in DB_COMPANIONS:
        companion = db_path.with_name(db_path.name + suffix)
        if companion.exists():
            _tighten(companion, FILE_MODE)
