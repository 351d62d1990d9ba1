"""fit_axes: every axis of one recording in one call; the command-to-axis map checked against the data."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from aquarom.aqua.identify import check_command_map, fit, fit_axes
from aquarom.aqua.params import preset
from aquarom.aqua.recording import recording_from_frame
from aquarom.aqua.synth import ImuNoise, synthesize_recording
from aquarom.errors import ParameterError

AXES3 = ("roll", "pitch", "yaw")
FAST = dict(multistart=False)


@pytest.fixture(scope="module")
def rec():
    df = synthesize_recording({a: preset(a) for a in AXES3}, duration=15.0, seed=5)
    return recording_from_frame(df, "rec")


@pytest.fixture(scope="module")
def swapped():
    df = synthesize_recording(
        {a: preset(a) for a in AXES3}, duration=15.0, seed=6, driven_by={"roll": "yaw", "yaw": "roll"}
    )
    return recording_from_frame(df, "swapped")


def _start(m, f=1.05):
    return m.replace(**{"body.c1": m.body.c1 * f, "flipper.k1": m.flipper.k1 / f})


def test_three_axes_recover_their_own_presets(rec):
    res = fit_axes(rec, {a: _start(preset(a)) for a in AXES3}, **FAST)
    assert res.axes == AXES3 and len(res) == 3
    for a in AXES3:
        truth = preset(a)
        assert res[a].model.axis == a and res[a].summary()["fit_pct_mean"] > 90.0
        for name, tv in (("c1", truth.body.c1), ("k1", truth.flipper.k1)):
            assert abs(res[a].estimate(name).value / tv - 1) < 0.05, (a, name, res[a].estimate(name).value, tv)
    assert res.command_map is not None and res.command_map.consistent
    assert res.sources[0]["t_end_s"] == pytest.approx(15.0)


def test_threads_give_the_same_result_as_one_by_one(rec):
    par = fit_axes(rec, axes=("roll", "yaw"), workers=2, **FAST)
    seq = fit_axes(rec, axes=("roll", "yaw"), workers=1, **FAST)
    single = fit([rec.experiment("yaw")], preset("yaw"), jacobian="sensitivities", **FAST)  # fit_axes' default
    for a in ("roll", "yaw"):
        for n in par[a].free:
            assert par[a].estimate(n).value == seq[a].estimate(n).value
    for n in single.free:
        assert single.estimate(n).value == par["yaw"].estimate(n).value


def test_learned_map_and_a_contradicted_declaration(rec, swapped):
    ok = check_command_map(rec)
    assert ok.learned == {a: a for a in AXES3} and ok.consistent
    for a in AXES3:
        assert ok.shares[a][a] > 0.5 and sum(ok.shares[a].values()) == pytest.approx(1.0)
    bad = check_command_map(swapped)
    assert bad.learned == {"roll": "yaw", "pitch": "pitch", "yaw": "roll"}
    assert set(bad.contradictions) == {"roll", "yaw"}
    with pytest.raises(ParameterError) as exc:
        fit_axes(swapped, **FAST)
    msg = str(exc.value)
    assert "axis roll" in msg and "axis yaw" in msg and "pitch" not in msg.split("Remedy")[0]
    assert "roll=yaw" in msg


def test_the_right_map_is_accepted_and_fits(swapped):
    res = fit_axes(swapped, axes=("roll",), command_map={"roll": "yaw"}, **FAST)
    e = res["roll"].estimate("k1")
    assert abs(e.value - preset("roll").flipper.k1) < 5 * e.se + 1e-3
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        unchecked = fit_axes(swapped, axes=("roll",), check_map=False, **FAST)  # wrong map, not checked
    assert unchecked["roll"].summary()["fit_pct_mean"] < res["roll"].summary()["fit_pct_mean"]


def test_bad_arguments(rec):
    with pytest.raises(ParameterError, match="surge"):
        fit_axes(rec, axes=("surge",))
    with pytest.raises(ParameterError, match="'some'"):
        fit_axes(rec, axes="some")
    with pytest.raises(ParameterError, match="command_map"):
        fit_axes(rec, axes=("roll",), command_map={"roll": "heave"})
    with pytest.raises(ParameterError, match="workers"):
        fit_axes(rec, axes=("roll",), workers=0)
    part = recording_from_frame(
        synthesize_recording({"pitch": preset("pitch")}, duration=5.0, noise=ImuNoise.none()), "p"
    )
    with pytest.raises(ParameterError, match="roll"):
        fit_axes(part, axes=("roll", "pitch"))
    assert fit_axes(part, axes="all", **FAST).axes == ("pitch",)
    assert np.isfinite(fit_axes(part, preset("pitch"), axes=("pitch",), **FAST)["pitch"].ssr)
