"""The fused compiled loop (MuJoCo stepped from compiled code) against the Python loop: the same run, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest


def _run(gait, loop, monkeypatch, **kw):
    import aquarom.quadruped.multibody.sim as S
    from aquarom.quadruped.multibody import StepOptions, simulate

    monkeypatch.setattr(S, "DEFAULT_LOOP", loop)
    opts = kw.pop("solver", StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.2))
    return simulate("paper", gait, soil=kw.pop("soil", "firm_mud"), solver=opts, **kw)


def test_engine_table_binds_the_bindings_library(walk_gait):
    from aquarom.quadruped.multibody import RobotParams, ServoParams, StepOptions
    from aquarom.quadruped.multibody._engine import ENGINE_FIELDS, engine_table
    from aquarom.quadruped.multibody.physics import Physics

    ph = Physics.from_params(RobotParams(), ServoParams(), StepOptions(), walk_gait.stance_point())
    ph.mujoco.mj_forward(ph.model, ph.data)
    eng = engine_table(ph)
    assert eng is not None and eng.shape == (len(ENGINE_FIELDS),)
    tab = dict(zip(ENGINE_FIELDS, eng.tolist()))
    assert tab["data"] == ph.data._address and tab["model"] == ph.model._address
    import ctypes

    read = ctypes.c_uint64.from_address
    assert read(tab["data"] + tab["off_efc_J"]).value == ph.data.efc_J.ctypes.data
    assert read(tab["data"] + tab["off_efc_D"]).value == ph.data.efc_D.ctypes.data
    assert read(tab["data"] + tab["off_efc_aref"]).value == ph.data.efc_aref.ctypes.data
    for name in ("mj_fwdActuation", "mj_fwdAcceleration", "mj_sensorAcc", "mj_checkAcc"):
        assert tab[name] != 0
    assert ctypes.c_int32.from_address(tab["data"] + tab["off_nefc"]).value == ph.data.nefc > 0


@pytest.mark.parametrize("soil,log_dt", [("firm_mud", 0.01), ("soft_clay", 0.007)])
def test_fused_loop_equals_python_loop(walk_gait, monkeypatch, soil, log_dt):
    from aquarom.quadruped.multibody import StepOptions

    opts = StepOptions(dt=1e-3, log_dt=log_dt, settle_time=0.2)
    seen: dict[str, list[float]] = {"python": [], "fused": []}
    runs = {
        loop: _run(walk_gait, loop, monkeypatch, soil=soil, solver=opts, duration=0.8033, progress=seen[loop].append)
        for loop in ("python", "fused")
    }
    a, b = runs["python"], runs["fused"]
    assert a.ok and b.ok and a.info["loop"] == "python" and b.info["loop"] == "fused"
    assert np.array_equal(a.t, b.t)
    assert np.array_equal(a.states, b.states)  # bit for bit
    for key in a.outputs:
        assert np.array_equal(np.asarray(a.outputs[key]), np.asarray(b.outputs[key]), equal_nan=True), key
    assert a.info["steps"] == b.info["steps"]
    assert 0.0 < seen["fused"][0] < 0.05 and seen["fused"][-1] == 1.0 and len(seen["fused"]) >= 50
    assert seen["fused"] == sorted(seen["fused"])


def test_fused_loop_equals_python_loop_engine_constraints(walk_gait, monkeypatch):
    """``constraints="engine"`` (MuJoCo's solver and ``mj_step2`` whole, the previous path): fused = Python loop."""
    from aquarom.quadruped.multibody import StepOptions

    opts = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.2, constraints="engine")
    a, b = (_run(walk_gait, loop, monkeypatch, solver=opts, duration=0.5) for loop in ("python", "fused"))
    assert a.ok and b.ok and a.info["loop"] == "python" and b.info["loop"] == "fused"
    assert np.array_equal(a.states, b.states)  # bit for bit
    for key in a.outputs:
        assert np.array_equal(np.asarray(a.outputs[key]), np.asarray(b.outputs[key]), equal_nan=True), key


def test_fused_loop_equals_python_loop_dense_solve(walk_gait, monkeypatch):
    """The dense solve (``sim.DEFAULT_SOLVE = "dense"``, the previous path) too: fused = Python loop, bit for bit."""
    import aquarom.quadruped.multibody.sim as S
    from aquarom.quadruped.multibody import StepOptions

    monkeypatch.setattr(S, "DEFAULT_SOLVE", "dense")
    opts = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.2)
    a, b = (_run(walk_gait, loop, monkeypatch, solver=opts, duration=0.5) for loop in ("python", "fused"))
    assert a.ok and b.ok and a.info["loop"] == "python" and b.info["loop"] == "fused"
    assert np.array_equal(a.states, b.states)  # bit for bit
    for key in a.outputs:
        assert np.array_equal(np.asarray(a.outputs[key]), np.asarray(b.outputs[key]), equal_nan=True), key


def test_fused_loop_stops_with_the_same_reason(walk_gait, monkeypatch):
    """A run that falls over (tilt limit forced low) fails at the same instant with the same reason in both loops."""
    from aquarom.quadruped.multibody import StepOptions
    from aquarom.results import Reason

    opts = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.2, max_tilt_deg=0.2)
    a = _run(walk_gait, "python", monkeypatch, solver=opts, duration=1.5)
    b = _run(walk_gait, "fused", monkeypatch, solver=opts, duration=1.5)
    assert a.reason is Reason.FELL_OVER and b.reason is Reason.FELL_OVER
    assert a.message == b.message and np.array_equal(a.states, b.states)


def test_bad_loop_name_is_refused(walk_gait):
    import aquarom.quadruped.multibody.sim as S
    from aquarom.errors import ParameterError
    from aquarom.quadruped.multibody import StepOptions, simulate

    old = S.DEFAULT_LOOP
    try:
        S.DEFAULT_LOOP = "turbo"
        with pytest.raises(ParameterError, match="loop = 'turbo'"):
            simulate("paper", walk_gait, duration=0.05, solver=StepOptions(settle_time=0.0))
    finally:
        S.DEFAULT_LOOP = old
