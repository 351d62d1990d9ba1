"""Recordings in the wrong units (time in ms, positions in mm) are refused with the evidence; the override lets them through."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
import pytest

from aquarom.errors import DataFormatError
from aquarom.swimmer.workbench import load_recording

DATA = Path(__file__).resolve().parents[3] / "examples" / "data" / "workbench_rowing_sc.csv"

CASES = {
    "milliseconds": ("time_s", 1000.0, "milliseconds"),
    "millimetres_x": ("x_m", 1000.0, "millimetres"),
}


def _scaled(tmp_path, column, factor):
    df = pd.read_csv(DATA, comment="#")
    df[column] = df[column] * factor
    path = tmp_path / f"{column}.csv"
    df.to_csv(path, index=False)
    return path, len(df)


def test_the_example_recording_passes():
    assert load_recording(DATA).t.size > 100


@pytest.mark.parametrize("case", sorted(CASES))
def test_implausible_recording_is_refused_and_the_override_accepts_it(case, tmp_path):
    column, factor, word = CASES[case]
    path, n = _scaled(tmp_path, column, factor)
    with pytest.raises(DataFormatError) as exc:
        load_recording(path)
    msg = str(exc.value)
    assert repr(column) in msg and word in msg and "--no-plausibility-checks" in msg and str(path) in msg
    assert load_recording(path, plausibility=False).t.size == n


def test_cli_compare_refuses_with_one_error_line(wb, tmp_path):
    path, _ = _scaled(tmp_path, "time_s", 1000.0)
    code, out, err = wb("compare", path, "--model", "sc", "--gait", "rowing")
    lines = [x for x in err.splitlines() if x.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:") and "time_s" in lines[0], err
    assert "Traceback" not in err and not out
