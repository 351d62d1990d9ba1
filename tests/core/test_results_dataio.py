"""SimResult and schema-checked table loading."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from aquarom.dataio import Column, TableSchema
from aquarom.errors import DataFormatError, IntegrationError
from aquarom.results import SimResult

SCHEMA = TableSchema(
    "test log",
    (
        Column("time_s", "s", "time"),
        Column("command_pct", "%", "command", ge=-100, le=100),
        Column("angle_deg", "deg", "angle", aliases=("Angle",)),
        Column("rate_deg_s", "deg/s", "rate", required=False),
    ),
)


def _result():
    t = np.linspace(0, 1, 11)
    return SimResult(
        t,
        np.c_[t, 2 * t],
        ("x", "v"),
        ("m", "m/s"),
        outputs={"f": 3 * t, "g": np.c_[t, t]},
        output_units={"f": "N"},
        info={"model": "toy"},
    )


def test_result_access_and_conversion():
    r = _result()
    assert r.ok and r.final("v") == 2.0 and r.unit("f") == "N"
    np.testing.assert_allclose(r["f"], 3 * r.t)
    df = r.to_pandas()
    assert list(df.columns) == ["x", "v", "f", "g[0]", "g[1]"] and df.index.name == "time_s"
    assert df.attrs["units"]["v"] == "m/s"
    ds = r.to_xarray()
    assert ds["x"].attrs["units"] == "m" and ds.attrs["status"] == "success"
    with pytest.raises(KeyError, match="no signal 'y'"):
        r["y"]


def test_failed_result_never_gives_numbers():
    r = SimResult.failed(
        "step size underflow at t=0.3 s", state_names=("x",), state_units=("m",), info={"model": "toy"}
    )
    assert not r.ok and r.status == "failed"
    with pytest.raises(IntegrationError, match="toy failed: step size underflow"):
        r.final("x")


def test_shape_checks():
    with pytest.raises(ValueError, match="expected"):
        SimResult(np.arange(3.0), np.zeros((4, 1)), ("x",), ("m",))


def _write(tmp_path, df, name="log.csv"):
    p = tmp_path / name
    if name.endswith(".parquet"):
        df.to_parquet(p)
    else:
        df.to_csv(p, index=False)
    return p


def test_load_csv_and_parquet_with_alias(tmp_path):
    df = pd.DataFrame({"time_s": [0, 0.1, 0.2], "command_pct": [0, 50, 50], "Angle": [0.0, 1.0, 2.0]})
    for name in ("log.csv", "log.parquet"):
        got = SCHEMA.load(_write(tmp_path, df, name))
        assert list(got.columns) == ["time_s", "command_pct", "angle_deg"]
        assert got["angle_deg"].tolist() == [0.0, 1.0, 2.0]


@pytest.mark.parametrize(
    "df, fragment",
    [
        (pd.DataFrame({"time_s": [0, 1], "command_pct": [0, 1]}), "missing column(s) 'angle_deg'"),
        (
            pd.DataFrame({"time_s": [0, 1, 1], "command_pct": [0, 1, 1], "angle_deg": [0, 1, 2]}),
            "'time_s' is not strictly increasing at row 3",
        ),
        (
            pd.DataFrame({"time_s": [0, 1], "command_pct": [0, 150], "angle_deg": [0, 1]}),
            "'command_pct' value 150 % at row 2 is above the valid range [-100, 100]",
        ),
        (
            pd.DataFrame({"time_s": [0, 1], "command_pct": [0, 1], "angle_deg": [0, np.nan]}),
            "'angle_deg' has 1 NaN/inf value(s), first at row 2",
        ),
        (
            pd.DataFrame({"time_s": [0, 1], "command_pct": [0, "x"], "angle_deg": [0, 1]}),
            "non-numeric value 'x' at row 2",
        ),
    ],
)
def test_bad_logs_named(tmp_path, df, fragment):
    p = _write(tmp_path, df)
    with pytest.raises(DataFormatError) as exc:
        SCHEMA.load(p)
    assert str(p) in str(exc.value) and fragment in str(exc.value)


def test_missing_file_and_type(tmp_path):
    with pytest.raises(DataFormatError, match="no such file"):
        SCHEMA.load(tmp_path / "nope.csv")
    (tmp_path / "x.xlsx").write_text("x")
    with pytest.raises(DataFormatError, match="unsupported file type"):
        SCHEMA.load(tmp_path / "x.xlsx")


def test_schema_markdown_lists_columns():
    md = SCHEMA.markdown()
    assert "`angle_deg` | deg | yes" in md and "`rate_deg_s` | deg/s | no" in md


def test_atomic_path_replaces_only_on_success(tmp_path):
    from aquarom.dataio import atomic_path

    target = tmp_path / "sub" / "out.csv"
    with atomic_path(target) as tmp:
        assert tmp.parent == target.parent and tmp.suffix == ".csv" and tmp != target
        tmp.write_text("first")
    assert target.read_text() == "first"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as tmp:
            tmp.write_text("half-writ")
            raise RuntimeError("killed")
    assert target.read_text() == "first"  # untouched
    assert sorted(p.name for p in target.parent.iterdir()) == ["out.csv"]  # no temporary left
