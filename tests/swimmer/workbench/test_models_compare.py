"""compare_models and the disagreement map (aquarom.swimmer.workbench.models_compare)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.swimmer import TRIDENT, simulate
from aquarom.swimmer.gaits import BuehlerGait, SinusoidGait
from aquarom.swimmer.workbench import models_compare as MC

FAST = TRIDENT.replace(pf_panels=12)
SIN = SinusoidGait(theta_offset=0.1, theta_max=0.5, period=0.4, phase=1.2)
ROW = BuehlerGait(theta_offset=0.15, theta_max=0.6, period=0.5, duty=0.3)


def test_the_table_equals_individual_simulate_runs():
    cmp = MC.compare_models(FAST, {"sin": SIN, "row": ROW}, strokes=1, samples_per_stroke=20)
    assert {r["model"] for r in cmp.rows} == {m.name for m in MC.COMPARED_MODELS}
    assert len(cmp.rows) == 2 * len(MC.COMPARED_MODELS)
    for gname, g in (("sin", SIN), ("row", ROW)):
        for m in MC.COMPARED_MODELS:
            if m.runner is None:
                r = simulate(FAST, g, model=m.name, backend=m.backend, strokes=1, samples_per_stroke=20)
            else:
                r = m.run(FAST, g, 1, 20)
            assert r.status == "success"
            T = r.metrics["duration_s"]
            assert cmp.value(gname, m.name, "forward_speed_m_s") == pytest.approx(
                r.metrics["forward_displacement_m"] / T, rel=1e-12, abs=1e-15
            )
            assert cmp.value(gname, m.name, "lateral_drift_m_s") == pytest.approx(
                r.metrics["lateral_displacement_m"] / T, rel=1e-12, abs=1e-15
            )
            assert cmp.value(gname, m.name, "turn_per_stroke_rad") == pytest.approx(
                r.metrics["heading_change_per_stroke_rad"], rel=1e-12, abs=1e-15
            )
            if m.name == "pf":
                assert math.isnan(cmp.value(gname, m.name, "peak_torque_n_m"))
            else:
                tau = r.outputs["joint_torque"]
                assert cmp.value(gname, m.name, "rms_torque_n_m") == pytest.approx(np.sqrt(np.mean(tau**2)), rel=1e-12)
                assert cmp.value(gname, m.name, "positive_work_j") == pytest.approx(r.metrics["positive_work_j"])
                assert cmp.value(gname, m.name, "cost_of_transport") == pytest.approx(r.metrics["cost_of_transport"])
    df = cmp.to_pandas()
    assert list(df.columns[:2]) == ["gait", "model"] and len(df) == len(cmp.rows)
    doc = cmp.to_json_dict()
    assert doc["units"]["forward_speed_m_s"] == "m/s" and doc["rows"][1]["peak_torque_n_m"] is None


def test_the_table_is_mirror_symmetric_under_mirrored_gaits():
    """Mirrored gait: same forward speed and torques, opposite drift and turn. Exact for the models
    whose fields are bitwise mirror-symmetric; to the integrator's tolerance for the tabulated hybrid
    (its field is mirror-symmetric to rounding only, so the adaptive steps differ: measured 1e-5 of the
    speed, 1e-4 of the work)."""
    cmp = MC.compare_models(FAST, {"g": SIN, "m": SIN.mirrored()}, strokes=1, samples_per_stroke=20)
    for m in MC.COMPARED_MODELS:
        tol = 1e-3 if m.name == "hybrid" else 1e-9
        v = {k: (cmp.value("g", m.name, k), cmp.value("m", m.name, k)) for k in MC.QUANTITIES}
        scale = abs(v["speed_m_s"][0])
        assert scale > 1e-4
        assert v["forward_speed_m_s"][1] == pytest.approx(v["forward_speed_m_s"][0], abs=tol * scale)
        assert v["lateral_drift_m_s"][1] == pytest.approx(-v["lateral_drift_m_s"][0], abs=tol * scale)
        assert v["turn_per_stroke_rad"][1] == pytest.approx(-v["turn_per_stroke_rad"][0], abs=tol)
        for k in ("peak_torque_n_m", "rms_torque_n_m", "positive_work_j"):
            a, b = v[k]
            assert (math.isnan(a) and math.isnan(b)) or b == pytest.approx(a, rel=tol)


def test_disagreement_of_a_model_with_itself_is_zero_and_the_map_resumes(tmp_path):
    kw: dict[str, Any] = dict(
        models=["sc", "sc", "pf"], periods=[0.5, 1.5], duties=[0.2, 0.6], strokes=1, store=tmp_path
    )
    ds = MC.disagreement_map(TRIDENT, **kw)
    assert list(ds["pair"].values) == ["sc|sc", "sc|pf", "sc|pf"]
    assert np.all(ds["speed_difference"].values[0] == 0.0)
    assert np.all(ds["turn_difference"].values[0] == 0.0)
    # SC and PF do disagree somewhere, and the difference is the stated formula
    d = ds["speed_difference"].values[1]
    assert np.nanmax(d) > 0.05
    a, b = ds["speed_m_s"].values[0], ds["speed_m_s"].values[2]
    assert np.allclose(d, np.abs(a - b) / np.maximum(np.maximum(abs(a), abs(b)), MC.SPEED_FLOOR))
    # durable: the chunk stores exist, and a second run reads them back (same numbers)
    assert any((tmp_path / "sc").iterdir()) and any((tmp_path / "pf").iterdir())
    again = MC.disagreement_map(TRIDENT, **kw)
    assert np.array_equal(again["speed_m_s"].values, ds["speed_m_s"].values)


def test_the_figure_has_one_panel_per_pair(tmp_path):
    ds = MC.disagreement_map(TRIDENT, models=["sc", "pf"], periods=[0.5, 1.5], duties=[0.2, 0.6], strokes=1)
    out = tmp_path / "map.png"
    MC.plot_disagreement(ds, out, "turn")
    assert out.stat().st_size > 1000


def test_bad_input_is_refused_before_computing():
    with pytest.raises(ParameterError, match="model = 'navier'"):
        MC.compare_models(TRIDENT, ["rowing"], models=["sc", "navier"])
    with pytest.raises(ParameterError, match="periods"):
        MC.disagreement_map(TRIDENT, models=["sc"], periods=[0.5, float("nan")])
    with pytest.raises(ParameterError, match="strokes"):
        MC.compare_models(TRIDENT, ["rowing"], strokes=0)
    with pytest.raises(ParameterError, match="duties"):
        MC.disagreement_map(TRIDENT, models=["sc"], duties=[0.5, 0.3])


def test_a_model_can_be_added_with_one_registry_entry(monkeypatch):
    def runner(params, gait, strokes, sps):
        return simulate(params, gait, model="sc", strokes=strokes, samples_per_stroke=sps)

    extra = MC.ComparedModel("sc-again", description="the SC model under another name", runner=runner)
    monkeypatch.setattr(MC, "COMPARED_MODELS", (*MC.COMPARED_MODELS[:1], extra))
    cmp = MC.compare_models(TRIDENT, {"row": ROW}, strokes=1)
    assert cmp.value("row", "sc-again", "speed_m_s") == cmp.value("row", "sc", "speed_m_s")


def test_the_fitted_mujoco_entry_is_the_mujoco_model_with_the_sc_fit():
    from aquarom.swimmer.mujoco_fit import SC_FIT_FLUIDCOEF
    from aquarom.swimmer.mujoco_model import MujocoFluid, simulate_mujoco

    (m,) = [m for m in MC.COMPARED_MODELS if m.name == "mujoco-fit"]
    a = m.run(TRIDENT, ROW, 1, 20)
    b = simulate_mujoco(
        TRIDENT,
        ROW,
        fluid=MujocoFluid.from_params(TRIDENT).with_fluidcoef(SC_FIT_FLUIDCOEF),
        strokes=1,
        samples_per_stroke=20,
    )
    assert np.array_equal(a.states, b.states)
    # and it is not the unfitted default: the fit changes the stroke
    c = simulate(TRIDENT, ROW, model="mujoco", strokes=1, samples_per_stroke=20)
    assert not np.allclose(a.states, c.states)


@pytest.mark.parametrize("name", ["hybrid", "lighthill"])
def test_the_hybrid_and_lighthill_rows_run_compiled_and_match_their_reference(name):
    """The comparison runs them in the compiled driver; their quantities are the reference backend's
    within 1e-3 (floored relative difference; measured <= 3e-4 over the presets at the default
    tolerances, the size of either backend's own error there: the positive work is left out of the
    compiled error control, and the reference integrates the motor clip without events)."""
    (entry,) = MC.model_names([name])
    assert entry.backend == "compiled"
    ref = MC.ComparedModel(name, "reference")
    for g in (SIN, ROW):
        c = MC.model_quantities(entry.run(FAST, g, 1, 20))
        r = MC.model_quantities(ref.run(FAST, g, 1, 20))
        assert abs(c["speed_m_s"]) > 1e-3
        for k in MC.QUANTITIES:
            floor = MC.TURN_FLOOR if k.startswith("turn") else (MC.SPEED_FLOOR if k.endswith("m_s") else 1e-9)
            assert float(MC.relative_difference(c[k], r[k], floor)) <= 1e-3, (name, k, c[k], r[k])
