"""Pose recordings: schema, Vicon-style exports, gaps and dropouts, strokes, comparison (synthetic signals)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from aquarom.errors import DataFormatError, ParameterError
from aquarom.swimmer.workbench.mocap import (
    RECORDING_SCHEMA,
    Recording,
    compare_strokes,
    load_recording,
    segment_strokes,
    synthesize_recording,
)

T = 1.38  # stroke period [s]
V = 0.05  # mean speed [m/s]
A = 0.01  # within-stroke surge [m]
YAW = math.radians(5.0)


def signal(n_strokes=10, n=6001):
    """Closed-form stroke: x = V t + A sin(2 pi t / T), yaw = YAW sin(2 pi t / T), along the initial heading."""
    t = np.linspace(0, n_strokes * T, n)
    w = 2 * np.pi * t / T
    return t, V * t + A * np.sin(w), 0.0 * t, YAW * np.sin(w)


def test_strokes_of_a_known_signal_match_the_closed_form():
    t, x, y, yaw = signal()
    s = segment_strokes(Recording(t, x, y, yaw), T)
    assert s.n == 10 and not s.excluded
    ph = s.phase
    # forward displacement within a stroke (in the frame at the stroke's start; heading changes by
    # YAW sin: the start heading is 0 each stroke, so the projection is exact)
    np.testing.assert_allclose(s.mean("forward"), V * T * ph + A * np.sin(2 * np.pi * ph), atol=1e-5)
    np.testing.assert_allclose(s.mean("yaw"), YAW * np.sin(2 * np.pi * ph), atol=1e-6)
    np.testing.assert_allclose(s.std("forward"), 0, atol=1e-6)
    assert s.mean_speed() == pytest.approx(V, rel=1e-6)


def test_rotated_and_offset_recording_gives_the_same_strokes():
    t, x, y, yaw = signal()
    base = segment_strokes(Recording(t, x, y, yaw), T)
    rec = synthesize_recording(
        t, x, y, yaw, rate_hz=300, noise_m=0, noise_deg=0, dropout_fraction=0, origin=(0.4, -0.3, 2.0)
    )
    s = segment_strokes(rec, T)
    np.testing.assert_allclose(s.mean("forward"), base.mean("forward"), atol=2e-5)
    np.testing.assert_allclose(s.mean("lateral"), 0, atol=2e-5)


@pytest.mark.parametrize("suffix", [".csv", ".parquet", ".vicon.csv"])
def test_gaps_and_dropouts_are_handled_and_reported(tmp_path, suffix):
    t, x, y, yaw = signal()
    rec = synthesize_recording(
        t, x, y, yaw, rate_hz=300, noise_m=0, noise_deg=0, dropout_fraction=0.02, gaps=[(3.0, 0.05), (6.0, 0.5)], seed=1
    )
    n_drop = int((~rec.valid).sum())
    path = rec.save(tmp_path / f"r{suffix}")
    back = load_recording(path)
    rep = back.report
    assert rep.nominal_rate_hz == pytest.approx(300.0)
    assert rep.n_dropouts == n_drop
    assert rep.n_gaps == 2 and rep.missing_frames == 15 + 150
    clean = back.resample(max_gap_s=0.1)
    assert clean.report.filled == n_drop + 15  # dropouts and the short gap filled
    assert clean.report.unfilled == 150  # the 0.5 s gap is not invented
    s = segment_strokes(clean, T)
    assert [k for k, _ in s.excluded] == [4]  # 6.0-6.5 s lies in stroke 4 (5.52-6.90 s)
    assert s.n == 9
    np.testing.assert_allclose(s.net_forward, V * T, atol=2e-4)


def test_resampling_to_another_rate():
    t, x, y, yaw = signal()
    rec = synthesize_recording(t, x, y, yaw, rate_hz=300, noise_m=0, noise_deg=0, dropout_fraction=0)
    r100 = rec.resample(100.0)
    assert np.allclose(np.diff(r100.t), 0.01)
    s300, s100 = segment_strokes(rec, T), segment_strokes(r100, T)
    np.testing.assert_allclose(s100.mean("forward"), s300.mean("forward"), atol=5e-5)


def test_comparison_recovers_a_known_speed_ratio_and_perfect_shape():
    t, x, y, yaw = signal()
    model = segment_strokes(Recording(t, x, y, yaw), T)
    robot_rec = synthesize_recording(
        t, x, y, yaw, rate_hz=300, scale=1 / 3.0, noise_m=2e-4, noise_deg=0.1, dropout_fraction=0.01, seed=4
    )
    robot = segment_strokes(robot_rec.resample(), T)
    cmp = compare_strokes(robot, model)
    assert cmp.speed_ratio == pytest.approx(3.0, rel=0.02)
    # the robot's strokes are the model's scaled by 1/3: the shape (normalised profile) fits well
    assert cmp.fit["forward"]["shape_fit_percent"] > 95
    assert cmp.fit["yaw"]["fit_percent"] > 90  # yaw is not scaled
    assert cmp.fit["forward"]["fit_percent"] < 50  # but the displacements differ three-fold
    d = cmp.to_dict()
    assert len(d["profiles"]["robot_forward_mean"]) == 101


def test_vicon_style_columns_and_units(tmp_path):
    p = tmp_path / "v.csv"
    lines = ["Objects", "100", ",,Trident:middle", "Frame,Sub Frame,RX,RY,RZ,TX,TY,TZ", ",,rad,rad,rad,mm,mm,mm"]
    for i in range(20):
        lines.append(f"{i + 5},0,0,0,{0.01 * i},{10.0 * i},{-5.0 * i},0")
    lines[8] = "8,0,0,0,,,,0"  # a dropout (empty cells)
    p.write_text("\n".join(lines) + "\n")
    rec = load_recording(p)
    assert rec.t[1] == pytest.approx(0.01) and rec.x[2] == pytest.approx(0.02) and rec.y[2] == pytest.approx(-0.01)
    assert rec.yaw[19] == pytest.approx(0.19)
    assert rec.report.n_dropouts == 1


@pytest.mark.parametrize(
    "frame, match",
    [
        (pd.DataFrame({"time_s": np.arange(20.0), "x_m": 0.0, "y_m": 0.0}), "missing column"),
        (
            pd.DataFrame(
                {"time_s": np.r_[np.arange(10.0), 5.0, np.arange(11.0, 20.0)], "x_m": 0.0, "y_m": 0.0, "yaw_deg": 0.0}
            ),
            "not strictly increasing at row 11",
        ),
        (
            pd.DataFrame({"time_s": np.arange(20.0), "x_m": ["a"] + [0.0] * 19, "y_m": 0.0, "yaw_deg": 0.0}),
            "non-numeric",
        ),
    ],
)
def test_bad_recordings_name_file_column_row(tmp_path, frame, match):
    p = tmp_path / "bad.csv"
    frame.to_csv(p, index=False)
    with pytest.raises(DataFormatError, match=match) as e:
        load_recording(p)
    assert "bad.csv" in str(e.value)


def test_bad_vicon_export(tmp_path):
    p = tmp_path / "v.csv"
    p.write_text("Objects\n300\n,,s\nFrame,Sub Frame,TX,TY\n,,mm,mm\n1,0,1,1\n")
    with pytest.raises(DataFormatError, match="missing column"):
        load_recording(p)


def test_segmentation_errors():
    t, x, y, yaw = signal(n_strokes=2)
    rec = Recording(t, x, y, yaw)
    with pytest.raises(ParameterError, match="complete stroke"):
        segment_strokes(rec, T, n_strokes=5)
    with pytest.raises(ParameterError, match="outside the recording"):
        segment_strokes(rec, T, t0=100.0)
    with pytest.raises(DataFormatError, match="no complete stroke"):
        segment_strokes(rec, 10.0)


def test_schema_is_documented():
    md = RECORDING_SCHEMA.markdown()
    for c in ("time_s", "x_m", "y_m", "yaw_deg"):
        assert f"`{c}`" in md
