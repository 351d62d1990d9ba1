"""The swimmer evaluator records its points' warnings: through a sweep into the dataset's ``warnings``.

The swimmer's own runs (``sc``, ``pf``) raise no warning today, so the warning point uses a gait
that warns when its joint table is built (inside ``simulate_batch``, as a user's gait may); a clean
point carries none, also through the real ``aquarom swimmer sweep``. The recording is per thread (the
chunks of a threads executor, the swimmer sweep's default, run concurrently): its own tests are in
``tests/core/test_recorded_warnings.py``.
"""

from __future__ import annotations

import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

from aquarom.errors import PhysicalLimitWarning
from aquarom.results import Reason
from aquarom.sweeps import Sweep, open_dataset
from aquarom.swimmer import GAITS, TRIDENT
from aquarom.swimmer.gaits import BuehlerGait
from aquarom.swimmer.workbench import SwimEvaluator, resolve

HOT_DEG = 45.0  # a stroke beyond this warns


class HotGait(BuehlerGait):
    """The rowing gait that warns (:class:`PhysicalLimitWarning`) when its stroke ends beyond 45 deg."""

    def joint_table(self, n_joints: int) -> np.ndarray:
        if self.theta_max > math.radians(HOT_DEG):
            warnings.warn(
                f"stroke end {math.degrees(self.theta_max):.0f} deg beyond {HOT_DEG:g} deg",
                PhysicalLimitWarning,
                stacklevel=2,
            )
        return super().joint_table(n_joints)


ROWING = GAITS["rowing"]
HOT = HotGait(**{k: getattr(ROWING, k) for k in ("theta_offset", "theta_max", "period", "duty", "phase")})
THETA_DEG = np.array([30.0, 50.0, 40.0, 60.0, 35.0, 55.0])


def _sweep(gait, tmp_path, name, executor="threads", category=PhysicalLimitWarning):
    t = resolve("theta_max_deg", gait, TRIDENT)
    ev = SwimEvaluator(gait, TRIDENT, (t,), strokes=2, threads=1)
    sw = Sweep({"theta_max": np.radians(THETA_DEG)}, ev, ["mean_speed_m_s"], chunk_size=3)
    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        ds = sw.run(tmp_path / f"{name}.sweep", executor=executor, workers=2)
    return ds, [w for w in shown if issubclass(w.category, category)]


@pytest.mark.parametrize("executor", ["threads", "serial"])
def test_a_warning_point_carries_its_warning_into_the_dataset(tmp_path, executor):
    ds, shown = _sweep(HOT, tmp_path, "hot", executor)
    text = [str(v) for v in ds["warnings"].values]
    for deg, got in zip(THETA_DEG, text):
        if deg > HOT_DEG:  # its own warning, once, and no other point's
            assert got == f"PhysicalLimitWarning: stroke end {deg:.0f} deg beyond 45 deg", (deg, got)
        else:  # a clean point in the same chunks (the same compiled batches) carries none
            assert got == "", (deg, got)
    assert (ds["reason"].values == Reason.SUCCESS).all()
    # the warning changes no number: the same speeds as the plain gait's sweep
    plain, none = _sweep(ROWING, tmp_path, "plain", executor)
    assert np.array_equal(ds["mean_speed_m_s"].values, plain["mean_speed_m_s"].values)
    assert none == [] and (plain["warnings"].values == "").all()
    # and the caller was told, once for the evaluator (every point's warnings are in the dataset)
    assert len(shown) == 1, [str(w.message) for w in shown]
    assert "beyond 45 deg" in str(shown[0].message) and "of 3 points of this batch warned" in str(shown[0].message)


def test_the_evaluators_result_records_each_warning_point():
    ev = SwimEvaluator(HOT, TRIDENT, (resolve("theta_max_deg", HOT, TRIDENT),), strokes=2, threads=1)
    with pytest.warns(
        PhysicalLimitWarning, match=r"swimmer point theta_max=0.8726\d*: stroke end 50 deg .*\(1 of 2 points"
    ):
        res = ev({"theta_max": np.radians([30.0, 50.0])})
    recs = res.info["warnings"]
    assert [r["index"] for r in recs] == [1]
    assert recs[0]["category"] == "aquarom.errors.PhysicalLimitWarning"
    assert recs[0]["point"] == {"theta_max": pytest.approx(math.radians(50.0))}
    clean = ev({"theta_max": np.radians([30.0, 40.0])})
    assert "warnings" not in clean.info


def test_a_clean_cli_sweep_has_an_empty_warnings_variable(tmp_path):
    out = tmp_path / "clean.nc"
    cmd = [sys.executable, "-m", "aquarom.cli", "swimmer", "sweep", "--vary", "period=0.8:1.4:2", "--strokes", "2"]
    proc = subprocess.run([*cmd, "--out", str(out), "--json"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    ds = open_dataset(out)
    assert ds["warnings"].shape == ds["mean_speed_m_s"].shape == (2,)
    assert (ds["warnings"].values.astype(str) == "").all()
    assert (ds["reason"].values == Reason.SUCCESS).all()


class AssemblyWarning(UserWarning):
    """What the monkeypatched result assembly warns (outside every point's own recording)."""


def _assembly_warns(monkeypatch, then_raise=False):
    """Make the evaluator's result assembly (``batch_reasons``, after each group's run) warn, and maybe fail."""
    from aquarom.swimmer.workbench import evaluators

    real = evaluators.batch_reasons

    def warning_batch_reasons(res):
        warnings.warn("the assembly warned", AssemblyWarning, stacklevel=2)
        if then_raise:
            raise RuntimeError("the assembly failed")
        return real(res)

    monkeypatch.setattr(evaluators, "batch_reasons", warning_batch_reasons)


def test_a_warning_outside_every_points_recording_reaches_the_caller_and_the_result(monkeypatch):
    from aquarom.sweeps.engine import point_warnings

    _assembly_warns(monkeypatch)
    ev = SwimEvaluator(HOT, TRIDENT, (resolve("theta_max_deg", HOT, TRIDENT),), strokes=2, threads=1)
    with pytest.warns(AssemblyWarning, match=r"swimmer batch of 2 points: the assembly warned"):
        res = ev({"theta_max": np.radians([30.0, 40.0])})
    recs = res.info["warnings"]
    assert recs == [{"category": f"{__name__}.AssemblyWarning", "message": "the assembly warned"}]
    # a record of the whole call (no index): the sweep engine gives it to every point of the batch
    assert point_warnings(res.info, 2) == ["AssemblyWarning: the assembly warned"] * 2
    assert (res.reason == Reason.SUCCESS).all()
    # warned once per evaluator, as a point's warning is; the record stays in every result
    with warnings.catch_warnings(record=True) as again:
        warnings.simplefilter("always")
        res2 = ev({"theta_max": np.radians([30.0, 40.0])})
    assert [w for w in again if issubclass(w.category, AssemblyWarning)] == []
    assert res2.info["warnings"] == recs


def test_a_warning_before_the_call_fails_still_reaches_the_caller(monkeypatch):
    _assembly_warns(monkeypatch, then_raise=True)
    ev = SwimEvaluator(HOT, TRIDENT, (resolve("theta_max_deg", HOT, TRIDENT),), strokes=2, threads=1)
    with (
        pytest.raises(RuntimeError, match="the assembly failed"),
        pytest.warns(AssemblyWarning, match="assembly warned"),
    ):
        ev({"theta_max": np.radians([30.0])})


def test_a_warning_of_the_whole_call_reaches_every_point_of_a_sweep(tmp_path, monkeypatch):
    _assembly_warns(monkeypatch)
    ds, shown = _sweep(HOT, tmp_path, "stray", "threads", (PhysicalLimitWarning, AssemblyWarning))
    for deg, got in zip(THETA_DEG, (str(v) for v in ds["warnings"].values)):
        own = [f"PhysicalLimitWarning: stroke end {deg:.0f} deg beyond 45 deg"] if deg > HOT_DEG else []
        assert got == "; ".join([*own, "AssemblyWarning: the assembly warned"]), (deg, got)
    # the caller was told of each, once per evaluator (the warning points' one, the whole call's one)
    assert sorted(w.category.__name__ for w in shown) == ["AssemblyWarning", "PhysicalLimitWarning"], shown
