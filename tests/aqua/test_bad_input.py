"""Bad input: a clear message naming the file, column or parameter and the value; nothing written."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from aquarom.aqua.logs import LOG_SCHEMA, load_log, write_log
from aquarom.aqua.params import AxisModel, Body, CommandFilter, FlipperMoment
from aquarom.aqua.simulation import piecewise_command, simulate
from aquarom.errors import DataFormatError, ParameterError


def _log(tmp_path, name="log.csv", **overrides):
    n = 50
    cols = {
        "time_s": np.arange(n) * 0.01,
        "command_pct": np.r_[np.zeros(10), np.full(40, 50.0)],
        "angle_deg": np.linspace(0, 3, n),
    }
    cols.update(overrides)
    df = pd.DataFrame({k: v for k, v in cols.items() if v is not None})
    p = tmp_path / name
    df.to_csv(p, index=False)
    return p


def test_good_log_loads_with_units(tmp_path):
    e = load_log(_log(tmp_path))
    assert e.n == 50 and e.angle[-1] == pytest.approx(math.radians(3.0)) and e.rate is None


def test_wrapped_angles_are_unwrapped(tmp_path):
    ang = np.r_[np.linspace(170, 179, 25), np.linspace(-179, -170, 25)]
    e = load_log(_log(tmp_path, angle_deg=ang))
    assert np.all(np.diff(np.degrees(e.angle)) > 0) and "unwrapped" in e.notes[0]


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        ({"angle_deg": None}, "is missing column(s) 'angle_deg'"),
        (
            {"command_pct": np.r_[np.zeros(10), np.full(39, 50.0), [150.0]]},
            "column 'command_pct' value 150 % at row 50 is above the valid range [-100, 100]",
        ),
        (
            {"angle_deg": np.r_[np.zeros(20), [np.nan], np.zeros(29)]},
            "column 'angle_deg' has 1 NaN/inf value(s), first at row 21",
        ),
        (
            {"time_s": np.r_[np.arange(30) * 0.01, np.arange(20) * 0.01]},
            "column 'time_s' is not strictly increasing at row 31",
        ),
    ],
)
def test_bad_logs_are_rejected_naming_file_column_row(tmp_path, overrides, fragment):
    p = _log(tmp_path, **overrides)
    with pytest.raises(DataFormatError) as exc:
        load_log(p)
    assert str(p) in str(exc.value) and fragment in str(exc.value)


def test_unreadable_files(tmp_path):
    with pytest.raises(DataFormatError, match="no such file"):
        load_log(tmp_path / "missing.csv")
    bad = tmp_path / "x.xlsx"
    bad.write_text("x")
    with pytest.raises(DataFormatError, match="unsupported file type"):
        load_log(bad)
    text = tmp_path / "t.csv"
    text.write_text(
        "time_s,command_pct,angle_deg\n0,0,0\n0.1,abc,0\n" + "".join(f"{0.1 * i + 0.1},0,0\n" for i in range(1, 12))
    )
    with pytest.raises(DataFormatError, match="non-numeric value 'abc' at row 2"):
        load_log(text)


def test_write_log_validates_before_writing(tmp_path):
    df = pd.DataFrame({"time_s": [0.0, 0.1], "command_pct": [0.0, 200.0], "angle_deg": [0.0, 0.0]})
    out = tmp_path / "o.csv"
    with pytest.raises(DataFormatError):
        write_log(out, df)
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "make, fragment",
    [
        (lambda: CommandFilter(tau=0.0), "CommandFilter.tau = 0 s is outside the valid range (0, 100]"),
        (lambda: CommandFilter(period=-1e-3), "CommandFilter.period = -0.001 s is outside the valid range"),
        (lambda: Body(c1=-2.0), "Body.c1 = -2 N m s/rad is outside the valid range [0, 1e+06]"),
        (lambda: Body(inertia=math.nan), "Body.inertia = nan kg m^2 is not a finite number"),
        (lambda: FlipperMoment(t_sat=0.0), "FlipperMoment.t_sat = 0 N m is outside the valid range (0, inf)"),
        (lambda: FlipperMoment(k2=-1.0), "FlipperMoment.k2 = -1 N m s^2/rad^2 is outside"),
        (lambda: FlipperMoment(form="exact"), "FlipperMoment.form = 'exact' is not valid"),
        (
            lambda: FlipperMoment(transient="literal", t_sat=1.0),
            "transient = 'literal' with saturation = 'feedback' is not supported",
        ),
        (
            lambda: AxisModel(surface_angle_max=1.2),
            "AxisModel.surface_angle_max = 1.2 rad is outside the valid range (0, 0.785398]",
        ),
        (lambda: AxisModel(body=Body(c1=900.0)), "body.c1 / body.inertia = 900 1/s"),
        (lambda: AxisModel(axis="heave"), "AxisModel.axis = 'heave' is not valid"),
    ],
)
def test_unphysical_parameters(make, fragment):
    with pytest.raises(ParameterError) as exc:
        make()
    assert fragment in str(exc.value)


def test_bad_commands_for_simulate():
    m = AxisModel()
    with pytest.raises(ParameterError, match=r"command\[3\] = 101 % is outside the valid range \[-100, 100\] %"):
        simulate(m, np.array([0.0, 0.0, 0.0, 101.0]))
    with pytest.raises(ParameterError, match=r"command\[1\] = nan is not a finite command"):
        simulate(m, np.array([0.0, math.nan]))
    with pytest.raises(ParameterError, match="a constant command needs duration"):
        simulate(m, 10.0)
    with pytest.raises(ParameterError, match="strictly increasing"):
        piecewise_command([0.0, 0.0], [1.0, 2.0])
    with pytest.raises(ParameterError, match="solver = 'rk2'"):
        simulate(m, 10.0, duration=1.0, solver="rk2")
    with pytest.raises(ParameterError, match="backend = 'gpu'"):
        simulate(m, 10.0, duration=1.0, backend="gpu")


def test_schema_markdown_lists_columns():
    md = LOG_SCHEMA.markdown()
    for c in ("time_s", "command_pct", "angle_deg", "rate_deg_s"):
        assert f"`{c}`" in md
