"""controller.atomic_file: a write into a folder that does not exist names the path asked for, not a temp file."""

from __future__ import annotations

from pathlib import Path

import pytest

from controller.atomic_file import atomic_write


def test_a_missing_folder_is_named_with_the_path_asked_for(tmp_path: Path) -> None:
    target = tmp_path / "missing" / "out.json"
    with pytest.raises(FileNotFoundError) as caught:
        atomic_write(target, lambda f: f.write(b"{}"))
    message = str(caught.value)
    assert f"cannot write {target}: the folder {target.parent} does not exist" in message
    assert ".tmp" not in message
    assert not target.parent.exists()
