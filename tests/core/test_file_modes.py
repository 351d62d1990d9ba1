"""Files written atomically get the mode a plain ``open()`` would give them (issue #10).

``tempfile.mkstemp`` creates 0600 files; ``atomic_path`` (and every writer built on it,
``write_json_atomic`` among them) must give 0666 & ~umask instead, and keep the mode of a
file it overwrites, so a report can be read by a colleague or a web server.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from aquarom.dataio import atomic_path, file_mode
from aquarom.jsonutil import write_json_atomic


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


@pytest.fixture
def umask():
    old = os.umask(0o022)
    yield lambda m: os.umask(m)
    os.umask(old)


@pytest.mark.parametrize("mask", [0o022, 0o077, 0o002])
def test_new_files_respect_the_umask(tmp_path: Path, umask, mask: int) -> None:
    umask(mask)
    with atomic_path(tmp_path / "a.csv") as tmp:
        tmp.write_text("x\n")
    write_json_atomic(tmp_path / "b.json", {"a": 1})
    expected = 0o666 & ~mask
    assert _mode(tmp_path / "a.csv") == expected
    assert _mode(tmp_path / "b.json") == expected
    # what a plain open() gives, for comparison
    (tmp_path / "plain").write_text("x")
    assert _mode(tmp_path / "plain") == expected
    assert file_mode(tmp_path / "new-file") == expected


@pytest.mark.parametrize("mask", [0o022, 0o077])
@pytest.mark.parametrize("existing", [0o644, 0o640, 0o600, 0o664])
def test_overwriting_keeps_the_existing_mode(tmp_path: Path, umask, mask: int, existing: int) -> None:
    umask(mask)
    p = tmp_path / "results.json"
    p.write_text("{}")
    os.chmod(p, existing)
    write_json_atomic(p, {"b": 2})
    assert p.read_text().strip().startswith("{")
    assert _mode(p) == existing
    with atomic_path(p) as tmp:
        tmp.write_text("{}\n")
    assert _mode(p) == existing


def test_a_failed_write_leaves_no_temporary_and_the_old_file(tmp_path: Path, umask) -> None:
    umask(0o022)
    p = tmp_path / "x.csv"
    p.write_text("old")
    os.chmod(p, 0o644)
    with pytest.raises(RuntimeError), atomic_path(p) as tmp:
        tmp.write_text("new")
        raise RuntimeError("boom")
    assert p.read_text() == "old" and _mode(p) == 0o644
    assert sorted(x.name for x in tmp_path.iterdir()) == ["x.csv"]
