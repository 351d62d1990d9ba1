"""Foreign, empty and truncated files of every format aquarom reads, through the CLI in subprocesses.

For each format (the trial store, a sweep NetCDF/Zarr, an optimisation journal, an AQUA log as
CSV/Parquet, a swimmer recording/mocap CSV, a quadruped requirements JSON) the command that reads it is given: a 0-byte file, a
truncated real file, and files of other formats (PNG bytes, random binary, another program's SQLite,
a NetCDF without aquarom's attributes, ...). Each must end with one ``error:`` line on stderr naming
the file and what was expected, exit status 2, no traceback, and the file's bytes and mtime
unchanged (hashed before and after). The Python API is checked for the same files where a command
would need a long computation first (``SimResult.from_json_dict``, ``open_dataset`` on Zarr).
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from aquarom.dataio import describe_file
from aquarom.errors import DataFormatError, ForeignFileError, StoreError
from aquarom.optimize import Space, TrialStore

ROOT = Path(__file__).resolve().parents[2]
DATA_OPT = ROOT / "tests" / "optimize" / "data"
DATA_SWEEP = ROOT / "tests" / "sweeps" / "data"
PNG = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(64))


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", "import sys; from aquarom.cli import main; sys.exit(main())", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=180,
        cwd=cwd,
        env={**os.environ, "COLUMNS": "400"},
    )


def _fingerprint(path: Path) -> tuple[str, int, list[str]]:
    siblings = sorted(p.name for p in path.parent.iterdir())
    if path.is_dir():
        h = hashlib.sha256()
        for f in sorted(path.rglob("*")):
            if f.is_file():
                h.update(f.name.encode() + f.read_bytes())
        return h.hexdigest(), path.stat().st_mtime_ns, siblings
    return hashlib.sha256(path.read_bytes()).hexdigest(), path.stat().st_mtime_ns, siblings


def _foreign_sqlite(path: Path) -> None:
    with sqlite3.connect(path) as c:
        c.execute("PRAGMA application_id = 0x4D504B47")  # another program's id
        c.execute("CREATE TABLE photos (id INTEGER PRIMARY KEY, name TEXT)")
        c.execute("INSERT INTO photos (name) VALUES ('a.jpg')")
    c.close()


def _plain_sqlite(path: Path) -> None:
    with sqlite3.connect(path) as c:
        c.execute("CREATE TABLE meta (key TEXT, value TEXT)")
        c.execute("INSERT INTO meta VALUES ('format', 'something-else')")
    c.close()


def _plain_netcdf(path: Path) -> None:
    import xarray as xr

    xr.Dataset({"temperature": (("x",), np.arange(4.0))}, attrs={"title": "not ours"}).to_netcdf(
        path, engine="h5netcdf"
    )


def _random(n: int = 4096, seed: int = 0) -> bytes:
    return np.random.default_rng(seed).integers(0, 256, n, dtype=np.uint8).tobytes()


def _trial_store(path: Path) -> None:
    space = Space.from_bounds({"period": (0.5, 3.0), "duty": (0.2, 0.8)})
    with TrialStore.create(path, space, objective="forward_displacement_m", objective_unit="m") as st:
        for v in (0.1, 0.2, 0.15):
            st.ask()
            st.tell(v)
    # one file, nothing in a -wal beside it (a truncated copy of the main file is what a user would have)
    with sqlite3.connect(path) as c:
        c.execute("PRAGMA wal_checkpoint(TRUNCATE)")
        c.execute("PRAGMA journal_mode = DELETE")
    c.close()


def _truncate(src_bytes: bytes, frac: float = 0.5) -> bytes:
    return src_bytes[: max(1, int(len(src_bytes) * frac))]


def _log_csv(path: Path) -> None:
    t = np.arange(0, 2, 0.01)
    rows = ["time_s,command_pct,angle_deg"] + [f"{a:.3f},{50.0:.1f},{10 * np.sin(a):.4f}" for a in t]
    path.write_text("\n".join(rows) + "\n")


def _recording_csv(path: Path) -> None:
    t = np.arange(0, 4, 0.02)
    rows = ["time_s,x_m,y_m,yaw_deg"] + [f"{a:.3f},{0.05 * a:.5f},{0.001 * a:.5f},{1.0:.2f}" for a in t]
    path.write_text("\n".join(rows) + "\n")


def _torn_csv(good: bytes) -> bytes:
    """A CSV cut in the middle of a row, after its first field (a copy interrupted there)."""
    lines = good.splitlines(keepends=True)
    keep = b"".join(lines[: len(lines) // 2])
    return keep + lines[len(lines) // 2].split(b",")[0] + b","


# format -> (file name, command args (FILE substituted), what the message must say it expected, builders)
def _cases() -> list[tuple[str, str, str, str]]:
    """(format, variant, file name, expected words) for every case tried."""
    out = []
    for variant in ("empty", "truncated", "png", "random", "foreign_sqlite", "plain_sqlite", "netcdf", "text"):
        out.append(("trial_store", variant, "study.db", "trial store"))
    for variant in ("empty", "truncated", "png", "random", "sqlite", "netcdf_plain", "classic_netcdf", "csv"):
        out.append(("sweep_nc", variant, "sweep.nc", "sweep"))
    for variant in ("png", "zarr_plain", "empty_dir", "damaged_zarr"):
        out.append(("sweep_zarr", variant, "sweep.zarr", "sweep"))
    out.append(("sweep_nc", "csv", "sweep.csv", "use .nc (netcdf) or .zarr"))
    for variant in ("png", "random", "sqlite", "json_other", "truncated_header", "garbage_rounds"):
        out.append(("journal", variant, "run.jsonl", "journal"))
    for variant in ("empty", "truncated", "png", "random", "sqlite", "netcdf_plain"):
        out.append(("aqua_log_csv", variant, "log.csv", "log"))
    for variant in ("empty", "truncated", "png", "csv_as_parquet"):
        out.append(("aqua_log_parquet", variant, "log.parquet", "log"))
    for variant in ("empty", "truncated", "png", "random", "sqlite"):
        out.append(("recording_csv", variant, "rec.csv", "recording"))
    for variant in ("empty", "truncated", "png", "random", "sqlite", "json_other"):
        out.append(("requirements_json", variant, "req.json", "requirements"))
    return out


def _make(fmt: str, variant: str, path: Path, tmp: Path) -> None:
    if variant == "empty":
        path.write_bytes(b"")
    elif variant == "png":
        path.write_bytes(PNG)
    elif variant == "random":
        path.write_bytes(_random())
    elif variant in ("foreign_sqlite", "sqlite"):
        _foreign_sqlite(path)
    elif variant == "plain_sqlite":
        _plain_sqlite(path)
    elif variant in ("netcdf", "netcdf_plain"):
        _plain_netcdf(path)
    elif variant == "zarr_plain":
        import xarray as xr

        xr.Dataset({"v": (("x",), np.arange(3.0))}).to_zarr(path, consolidated=False)
    elif variant == "empty_dir":
        path.mkdir()
    elif variant == "damaged_zarr":
        path.mkdir()
        (path / ".zgroup").write_bytes(_random(64))
    elif variant == "classic_netcdf":
        path.write_bytes(b"CDF\x01" + _random(256))
    elif variant == "text":
        path.write_text("this is a note, not a database\n")
    elif variant == "csv":
        path.write_text("a,b\n1,2\n")
    elif variant == "json_other":
        path.write_text(json.dumps({"format": "something-else", "data": [1, 2]}) + "\n")
    elif variant == "truncated_header":
        good = (DATA_OPT / "journal_v1.jsonl").read_bytes().splitlines()[0]
        path.write_bytes(good[: len(good) // 2])
    elif variant == "garbage_rounds":
        lines = (DATA_OPT / "journal_v1.jsonl").read_bytes().splitlines()
        path.write_bytes(b"\n".join([lines[0], b"not json", b"more garbage", b"\x00\x01"]) + b"\n")
    elif variant == "csv_as_parquet":
        _log_csv(path)
    elif variant == "truncated":
        real = tmp / ("real" + path.suffix)
        if fmt == "trial_store":
            _trial_store(real)
            path.write_bytes(_truncate(real.read_bytes()))
        elif fmt == "sweep_nc":
            path.write_bytes(_truncate((DATA_SWEEP / "sweep_v1.nc").read_bytes()))
        elif fmt == "aqua_log_csv":
            _log_csv(real)
            path.write_bytes(_torn_csv(real.read_bytes()))
        elif fmt == "aqua_log_parquet":
            import pandas as pd

            _log_csv(tmp / "real.csv")
            pd.read_csv(tmp / "real.csv").to_parquet(real)
            path.write_bytes(_truncate(real.read_bytes()))
        elif fmt == "recording_csv":
            _recording_csv(real)
            path.write_bytes(_torn_csv(real.read_bytes()))
        elif fmt == "requirements_json":
            doc = {"schema": "aquarom.quadruped.requirements/1", "design": {"torque_n_m": 16.0, "speed_rad_s": 0.45}}
            path.write_bytes(_truncate(json.dumps(doc).encode()))
    else:  # pragma: no cover
        raise AssertionError(variant)


def _command(fmt: str, path: Path) -> list[str]:
    if fmt == "trial_store":
        return ["swimmer", "trial", "status", "--store", str(path)]
    if fmt in ("sweep_nc", "sweep_zarr"):
        return ["swimmer", "optimize", "--sweep", str(path), "--plot", str(path.parent / "o.png"), "--max-evals", "5"]
    if fmt == "journal":
        return ["swimmer", "optimize", "--journal", str(path), "--max-evals", "5", "--strokes", "1"]
    if fmt.startswith("aqua_log"):
        return ["aqua", "simulate", "--log", str(path)]
    if fmt == "recording_csv":
        return ["swimmer", "compare", str(path)]
    if fmt == "requirements_json":
        return ["quadruped", "actuator", "size", "--requirements", str(path)]
    raise AssertionError(fmt)  # pragma: no cover


CASES = _cases()


@pytest.mark.parametrize(("fmt", "variant", "name", "expected"), CASES, ids=[f"{c[0]}-{c[1]}" for c in CASES])
def test_a_foreign_file_is_refused_in_one_line_and_left_unchanged(tmp_path, fmt, variant, name, expected):
    path = tmp_path / name
    _make(fmt, variant, path, tmp_path)
    before = _fingerprint(path)
    r = _cli(*_command(fmt, path), cwd=tmp_path)
    assert "Traceback" not in r.stderr, r.stderr
    # (a progress bar, transient on a terminal, may have been drawn before a check inside the run)
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip() and "━" not in ln]
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert len(lines) == 1 and lines[0].startswith("error:"), r.stderr
    msg = lines[0]
    assert name in msg, msg  # names the file
    assert expected in msg.lower(), msg  # and what was expected
    assert _fingerprint(path) == before, f"{path} changed (or a file appeared beside it)"
    assert not (tmp_path / "o.png").exists()


def test_describe_file_names_what_it_sees(tmp_path):
    cases = {
        "e": (b"", "empty (0 bytes)"),
        "p": (PNG, "a PNG image"),
        "r": (_random(), "binary data"),
        "t": (b"a,b\n1,2\n", "text"),
        "j": (b'{"a": 1}', "JSON text"),
        "h": (b"\x89HDF\r\n\x1a\n" + bytes(16), "an HDF5/NetCDF-4 file"),
    }
    for name, (data, want) in cases.items():
        (tmp_path / name).write_bytes(data)
        assert describe_file(tmp_path / name) == want
    _foreign_sqlite(tmp_path / "s")
    assert describe_file(tmp_path / "s") == "an SQLite database"
    assert describe_file(tmp_path / "missing") == "missing"


def test_trial_store_errors_are_both_store_and_format_errors(tmp_path):
    (tmp_path / "x.db").write_bytes(b"")
    with pytest.raises(ForeignFileError) as e:
        TrialStore(tmp_path / "x.db")
    assert isinstance(e.value, StoreError) and isinstance(e.value, DataFormatError)


def test_a_newer_trial_store_is_refused_untouched(tmp_path):
    p = tmp_path / "new.db"
    _trial_store(p)
    with sqlite3.connect(p) as c:
        c.execute("PRAGMA user_version = 99")
    c.close()
    before = _fingerprint(p)
    with pytest.raises(ForeignFileError, match="newer aquarom .*version 99"):
        TrialStore(p)
    assert _fingerprint(p) == before


def test_a_sweep_of_a_newer_format_and_a_foreign_zarr_are_refused(tmp_path):
    import xarray as xr

    from aquarom.sweeps import open_dataset

    ds = open_dataset(DATA_SWEEP / "sweep_v1.nc")  # a sweep saved before the identity attributes: still read
    assert "status" in ds
    newer = ds.copy()
    newer.attrs.update({"aquarom_kind": "sweep", "aquarom_sweep_format": 7})
    newer["message"] = newer["message"].astype(str)
    newer.to_netcdf(tmp_path / "newer.nc", engine="h5netcdf")
    with pytest.raises(ForeignFileError, match="newer aquarom"):
        open_dataset(tmp_path / "newer.nc")
    xr.Dataset({"v": (("x",), np.arange(3.0))}).to_zarr(tmp_path / "other.zarr", consolidated=False)
    before = _fingerprint(tmp_path / "other.zarr")
    with pytest.raises(ForeignFileError, match="not an aquarom sweep"):
        open_dataset(tmp_path / "other.zarr")
    assert _fingerprint(tmp_path / "other.zarr") == before
    (tmp_path / "file.zarr").write_bytes(PNG)
    with pytest.raises(ForeignFileError, match="a PNG image, not a Zarr sweep"):
        open_dataset(tmp_path / "file.zarr")


@pytest.mark.parametrize(
    "doc",
    [[], {"format": "x"}, {"t": [0, 1], "state_names": ["a"], "state_units": ["m"], "states": "zz", "status": "ok"}],
)
def test_simresult_from_a_foreign_json_document_is_a_format_error(doc):
    from aquarom.results import SimResult

    with pytest.raises(DataFormatError):
        SimResult.from_json_dict(doc)


def test_simresult_json_never_imports_a_class_outside_aquarom():
    from aquarom.results import SimResult

    doc = {
        "t": [0.0],
        "state_names": [],
        "state_units": [],
        "states": [],
        "status": "success",
        "params": {"class": "this_module_does_not_exist_xyz:Thing", "values": {}},
    }
    with pytest.raises(DataFormatError, match="not an aquarom class"):
        SimResult.from_json_dict(doc)


@pytest.mark.parametrize("variant", ["png", "foreign_sqlite", "empty"])
def test_trial_new_overwrite_never_replaces_a_file_that_is_not_a_store(tmp_path, variant):
    path = tmp_path / "study.db"
    _make("trial_store", variant, path, tmp_path)
    before = _fingerprint(path)
    r = _cli("swimmer", "trial", "new", "--store", str(path), "--overwrite", cwd=tmp_path)
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error:"), r.stderr
    assert "overwrite replaces only an aquarom trial store" in lines[0] and "study.db" in lines[0]
    assert _fingerprint(path) == before


def test_a_sweep_chunk_store_path_that_is_a_file_or_holds_a_foreign_manifest_is_refused(tmp_path):
    from aquarom.sweeps import Grid
    from aquarom.sweeps.store import ChunkStore

    grid = Grid.from_mapping({"a": np.linspace(0, 1, 3)})
    f = tmp_path / "parts"
    f.write_bytes(PNG)
    before = _fingerprint(f)
    with pytest.raises(ForeignFileError, match="a PNG image, not a sweep chunk store"):
        ChunkStore.open(f, grid, ["m"], chunk_size=2)
    assert _fingerprint(f) == before
    d = tmp_path / "d"
    d.mkdir()
    (d / "manifest.json").write_text("[1, 2, 3]")
    with pytest.raises(StoreError, match="not an aquarom sweep store"):
        ChunkStore.open(d, grid, ["m"], chunk_size=2)
    with pytest.raises(StoreError, match="not an aquarom sweep store"):
        ChunkStore.load(d)
    (d / "manifest.json").write_bytes(_random(100))
    with pytest.raises(StoreError, match="manifest"):
        ChunkStore.load(d)


@pytest.mark.parametrize("variant", ["png", "text", "foreign_dir"])
def test_swimmer_sweep_store_that_is_not_a_chunk_store_is_refused_before_the_sweep(tmp_path, variant):
    store = tmp_path / "parts"
    if variant == "foreign_dir":
        store.mkdir()
        (store / "photo.png").write_bytes(PNG)
    else:
        _make("sweep_store", variant, store, tmp_path)
    before = _fingerprint(store)
    r = _cli("swimmer", "sweep", "--vary", "period=0.5:3:3", "--out", tmp_path / "x.nc", "--store", store, cwd=tmp_path)
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("error:"), r.stderr
    assert "parts" in lines[0] and "sweep" in lines[0]
    assert _fingerprint(store) == before and not (tmp_path / "x.nc").exists()
