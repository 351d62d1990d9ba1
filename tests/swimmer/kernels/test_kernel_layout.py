"""The layout the compiled kernels share with Python, and the guard against a stale on-disk cache."""

from __future__ import annotations

from pathlib import Path

import pytest

from aquarom.integrate import dopri5
from aquarom.swimmer import METRICS, TRIDENT
from aquarom.swimmer.gaits import TABLE_COLUMNS
from aquarom.swimmer.kernels import driver, layout, sc3
from aquarom.swimmer.kernels.layout import GAIT, METRIC, PARAM, pack_params


def test_layouts_are_dense_and_named_once():
    for index in (PARAM, METRIC, GAIT, layout.INFO, layout.SROW):
        assert list(index) == list(range(len(index)))
    assert METRIC._fields == METRICS and GAIT._fields == TABLE_COLUMNS
    assert layout.N_PARAMS == len(PARAM._fields) == pack_params(TRIDENT, "sc").size


def test_pack_params_reads_the_parameters_by_name():
    p = TRIDENT.replace(coefficient_basis="per_link", motor_model="symmetric", center_of_pressure=0.7)
    P = pack_params(p, "sc")
    assert P[PARAM.n_links] == 3 and P[PARAM.base_link] == 1 and P[PARAM.link_length] == 0.18
    assert P[PARAM.mass_transverse] == p.link_mass + p.added_mass_transverse
    assert P[PARAM.drag_transverse] == p.drag_transverse and P[PARAM.center_of_pressure] == 0.7
    assert P[PARAM.motor] == layout.MOTOR_SYMMETRIC and P[PARAM.generic] == 0.0
    e = TRIDENT.pf_ellipse()
    Q = pack_params(TRIDENT, "pf")
    assert Q[PARAM.mass_axial] == e["mass"] + e["added_axial"] and Q[PARAM.drag_axial] == 0.0


def test_compiled_code_is_current_and_a_stale_build_is_detected(monkeypatch):
    assert driver.stale_modules() == []
    for m in driver.MODULES:
        assert m.built_from() == layout.SOURCE_ID
    # a layout or source change after the cache was written: every module is reported stale
    monkeypatch.setattr(layout, "SOURCE_ID", layout.SOURCE_ID + 1)
    assert len(driver.stale_modules()) == len(driver.MODULES) + 1


@pytest.mark.parametrize("module", [driver, sc3, dopri5], ids=["driver", "sc3", "dopri5"])
def test_source_id_changes_with_any_source_the_kernels_depend_on(monkeypatch, module):
    base = layout._source_id()
    assert base == layout.SOURCE_ID
    target = Path(module.__file__).resolve()
    real = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda self: real(self) + (b"#" if self.resolve() == target else b""))
    assert layout._source_id() != base


def test_every_kernel_follows_the_numba_policy():
    from numba.core.registry import CPUDispatcher

    n = 0
    for m in (*driver.MODULES, driver):
        for f in vars(m).values():
            if isinstance(f, CPUDispatcher) and f.py_func.__module__ == m.__name__:
                n += 1
                # the policy: no fastmath, or fused multiply-add alone (NaN and inf stay meaningful)
                assert set(f.targetoptions.get("fastmath") or ()) <= {"contract"}, f
                assert f.targetoptions.get("nogil") and f.targetoptions.get("error_model") == "numpy", f
                assert f._cache.__class__.__name__ == "FunctionCache", f  # cached on disk
                assert hasattr(m, "built_from")
    assert n >= 25
