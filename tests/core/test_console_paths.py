"""The output-path policy (:func:`aquarom.console.check_output`), checked directly (issue #10)."""

from __future__ import annotations

from pathlib import Path

import pytest

from aquarom import console
from aquarom.console import PLOT_SUFFIXES, check_output, video_suffixes
from aquarom.errors import ParameterError


@pytest.fixture
def wd(tmp_path: Path, monkeypatch) -> Path:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a_file").write_text("x")
    (tmp_path / "a_dir.png").mkdir()
    (tmp_path / "store.zarr").mkdir()
    return tmp_path


def _listing(p: Path) -> list[str]:
    return sorted(str(x.relative_to(p)) for x in p.rglob("*"))


@pytest.mark.parametrize(
    "value, fragment",
    [
        ("/proc/fig.png", "cannot write in the directory '/proc'"),
        ("/sys/fig.png", "cannot write in the directory '/sys'"),
        ("a_file/fig.png", "'a_file' is not a directory"),
        ("/nonexistent/sub/fig.png", "the directory '/nonexistent/sub' does not exist"),
        ("a_dir.png", "is an existing directory"),
        ("fig.jpg", "has extension '.jpg'; valid: .png, .pdf, .svg"),
        ("fig", "has no extension"),
        ("", "--plot is empty"),
    ],
)
def test_refused_before_anything_is_written(wd: Path, value: str, fragment: str) -> None:
    before = _listing(wd)
    with pytest.raises(ParameterError) as e:
        check_output(value, option="--plot", suffixes=PLOT_SUFFIXES)
    msg = str(e.value)
    assert fragment in msg and "--plot" in msg and "\n" not in msg
    assert _listing(wd) == before
    assert not Path("/nonexistent").exists()


def test_accepted_paths(wd: Path) -> None:
    assert check_output("fig.PNG", option="--plot", suffixes=PLOT_SUFFIXES) == Path("fig.PNG")
    assert check_output(wd / "fig.svg", option="--plot", suffixes=PLOT_SUFFIXES) == wd / "fig.svg"
    (wd / "old.pdf").write_text("x")  # overwriting a file is allowed
    check_output("old.pdf", option="--plot", suffixes=PLOT_SUFFIXES)
    # a store that is a directory, where the command says so
    check_output("store.zarr", option="--out", suffixes=(".nc", ".zarr"), directory_suffixes=(".zarr",))
    with pytest.raises(ParameterError, match="existing directory"):
        check_output("store.zarr", option="--out", suffixes=(".nc", ".zarr"))
    assert not (wd / "fig.PNG").exists() and not (wd / "fig.svg").exists()  # checking writes nothing


def test_an_output_directory_may_be_created_as_a_leaf_only(wd: Path) -> None:
    before = _listing(wd)
    assert check_output("results", option="--out", kind="dir") == Path("results")
    check_output("store.zarr", option="--out", kind="dir")  # an existing directory
    assert _listing(wd) == before  # the check itself creates nothing
    with pytest.raises(ParameterError, match="does not exist"):
        check_output("missing/results", option="--out", kind="dir")
    with pytest.raises(ParameterError, match="is an existing file"):
        check_output("a_file", option="--out", kind="dir")
    with pytest.raises(ParameterError, match="cannot write"):
        check_output("/proc/results", option="--out", kind="dir")


def test_video_formats_depend_on_ffmpeg(wd: Path, monkeypatch) -> None:
    monkeypatch.setattr(console.shutil, "which", lambda name: None)
    assert video_suffixes() == (".gif",)
    with pytest.raises(ParameterError, match=r"\.mp4 needs ffmpeg, which is not installed"):
        check_output("run.mp4", option="--animate", suffixes=video_suffixes)
    check_output("run.gif", option="--animate", suffixes=video_suffixes)
    monkeypatch.setattr(console.shutil, "which", lambda name: "/usr/bin/ffmpeg")
    assert ".mp4" in video_suffixes()
    check_output("run.mp4", option="--animate", suffixes=video_suffixes)
