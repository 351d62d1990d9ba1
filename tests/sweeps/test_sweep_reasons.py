"""Failure reasons in sweeps: stored per point, counted by cause, read from stores and files made before."""

from __future__ import annotations

import json
import shutil
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from aquarom.errors import AquaromDeprecationWarning, IntegrationError
from aquarom.optimize.evaluator import as_batch_result, reasons_from_status
from aquarom.results import BatchResult, Reason
from aquarom.sweeps import (
    ChunkStore,
    Sweep,
    counts,
    failures,
    heatmap,
    normalise_status,
    open_dataset,
    pointwise,
    save_dataset,
    to_dataset,
)

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from toymodels import bowl, bowl_batch, bowl_reasons  # noqa: E402

AXES = {"a": np.linspace(-3, 3, 31), "b": np.linspace(-4, 0, 21)}
#: the grid of the stores made by aquarom 0.1 (tests/sweeps/data/make_v1_fixtures.py)
V1_AXES = {"a": np.linspace(3.0, -3.0, 13), "b": np.linspace(-4.0, 0.0, 6)}


def masks(ds):
    A, B = np.meshgrid(ds["a"].values, ds["b"].values, indexing="ij")
    return (A > 2.5) & (B > -1), (A < -2.5) & (B < -3.5)


def test_reasons_are_stored_per_point_and_counted_by_cause(tmp_path):
    sw = Sweep(AXES, evaluate=bowl_reasons, metrics=["f", "g"], chunk_size=64)
    ds = sw.run(tmp_path / "s", executor="threads", workers=2)
    blow, steps = masks(ds)
    assert blow.sum() > 0 and steps.sum() > 0
    expected = np.where(blow, Reason.BLOW_UP, np.where(steps, Reason.MAX_STEPS, Reason.SUCCESS))
    np.testing.assert_array_equal(ds["reason"].values, expected)
    # CF flags name every Reason, value for value
    attrs = ds["reason"].attrs
    assert dict(zip(attrs["flag_meanings"].split(), np.asarray(attrs["flag_values"]).tolist())) == {
        m.label: int(m) for m in Reason
    }
    # the derived status: failed exactly where the reason is a failure
    np.testing.assert_array_equal(ds["status"].values == 2, blow | steps)
    want = {"blow_up": int(blow.sum()), "max_steps": int(steps.sum())}
    assert failures(ds) == want == json.loads(ds.attrs["failures_json"])
    assert list(failures(ds)) == sorted(want, key=lambda k: -want[k])  # most frequent first
    assert ds.attrs["n_failed"] == sum(want.values())
    assert all("max_steps" in m or "step budget" in m for m in ds["message"].values[steps])
    # the chunk files hold the reasons (and the old status beside them)
    cs = ChunkStore.load(tmp_path / "s")
    m, r, msg = cs.read_chunk(0)
    np.testing.assert_array_equal(r, expected.ravel()[:64])
    with np.load(cs.chunk_dir / "c0000000.npz") as z:
        np.testing.assert_array_equal(z["status"], np.where(r == 0, 1, 2))
    # and the saved file keeps them
    back = open_dataset(save_dataset(ds, tmp_path / "s.nc"))
    assert failures(back) == want
    np.testing.assert_array_equal(back["reason"].values, expected)


def test_progress_counts_failures_by_cause():
    seen = []
    Sweep(AXES, evaluate=bowl_reasons, metrics=["f"], chunk_size=100).run(progress=seen.append, executor="serial")
    last = seen[-1]
    # blow_up: a in {2.6, 2.8, 3.0} x b in {-0.8 .. 0} (5); max_steps: a in {-3, -2.8, -2.6} x b in {-4, -3.8, -3.6}
    assert dict(last.failures) == {"blow_up": 15, "max_steps": 9}
    assert last.failed == 24 and seen[0].failures == {}


def test_pointwise_turns_exceptions_into_model_errors_and_keeps_integration_reasons():
    def model(a, b):
        if a > 2:
            raise IntegrationError("step size underflow at t = 0.1 s", reason=Reason.STEP_UNDERFLOW)
        return bowl(a, b)

    ds = Sweep(AXES, evaluate=pointwise(model, ["f", "g"]), metrics=["f", "g"]).run(executor="serial")
    A, B = np.meshgrid(ds["a"].values, ds["b"].values, indexing="ij")
    np.testing.assert_array_equal(ds["reason"].values == Reason.STEP_UNDERFLOW, A > 2)
    assert failures(ds) == {"step_underflow": int((A > 2).sum())}
    plain = Sweep(AXES, evaluate=pointwise(bowl, ["f", "g"]), metrics=["f", "g"]).run(executor="serial")
    blow, _ = masks(plain)
    np.testing.assert_array_equal(plain["reason"].values == Reason.MODEL_ERROR, blow)
    msg = plain["message"].values[blow][0]
    assert msg.startswith("FloatingPointError: integration blew up") and Reason.MODEL_ERROR.hint in msg


def test_pointwise_may_report_a_reason():
    def model(a, b):
        return {"f": a}, (Reason.TOO_SHORT if a < 0 else "")

    b = pointwise(model, ["f"])({"a": np.array([-1.0, 1.0]), "b": np.array([0.0, 0.0])})
    assert isinstance(b, BatchResult) and b.reasons == (Reason.TOO_SHORT, Reason.SUCCESS)
    assert "too short" in b.message[0] and b.message[1] == ""


@pytest.mark.parametrize(
    "status, want",
    [
        (np.array([True, False]), [Reason.SUCCESS, Reason.MODEL_ERROR]),
        (["success", "failed"], [Reason.SUCCESS, Reason.MODEL_ERROR]),
        (["ok", "max_steps"], [Reason.SUCCESS, Reason.MAX_STEPS]),
        (np.array([1, 2]), [Reason.SUCCESS, Reason.MODEL_ERROR]),
        ([Reason.SUCCESS, Reason.BLOW_UP], [Reason.SUCCESS, Reason.BLOW_UP]),
    ],
)
def test_the_older_evaluator_status_forms(status, want):
    assert reasons_from_status(status, 2).tolist() == [int(w) for w in want]
    b = as_batch_result(({"f": [1.0, np.nan]}, status, ["", ""]), 2)
    assert b.reasons == tuple(want)
    assert b.message[1]  # a failure without a message gets its reason's text


@pytest.mark.parametrize(
    "status, match",
    [(np.array([1, 3]), "status codes"), (["success", "broken"], "'broken'"), (np.ones(3, bool), "shape")],
)
def test_bad_status_is_refused(status, match):
    with pytest.raises(ValueError, match=match):
        reasons_from_status(status, 2)


def test_the_old_status_helper_still_works_and_warns():
    with pytest.warns(AquaromDeprecationWarning, match="reasons_from_status"):
        codes = normalise_status(np.array([True, False]), 2)
    assert codes.tolist() == [1, 2]


def test_a_store_written_before_reasons_resumes(tmp_path):
    """A chunk store of aquarom 0.1 (status only) resumes: nothing stored is recomputed, its failures read as model_error."""
    store = tmp_path / "store"
    shutil.copytree(HERE / "data" / "store_v1", store)
    old = {p.name: p.read_bytes() for p in (store / "chunks").glob("c*.npz")}
    assert len(old) == 3
    calls = []

    def counting(points):
        calls.append(points["a"].size)
        return bowl_reasons(points)

    sw = Sweep(V1_AXES, evaluate=counting, metrics=["f", "g"], chunk_size=10, inputs={"model": "bowl"})
    ds = sw.run(store, executor="serial")
    assert sum(calls) == 78 - 30  # only the 5 pending chunks
    assert {p.name: p.read_bytes() for p in (store / "chunks").glob("c*.npz") if p.name in old} == old
    fresh = Sweep(V1_AXES, evaluate=bowl_reasons, metrics=["f", "g"]).run(executor="serial")
    np.testing.assert_array_equal(ds["status"].values, fresh["status"].values)
    np.testing.assert_allclose(ds["f"].values, fresh["f"].values, equal_nan=True)
    # the old chunks did not record a cause: model_error there, the evaluator's causes elsewhere
    r_old, r_new = ds["reason"].values.ravel()[:30], ds["reason"].values.ravel()[30:]
    assert set(np.unique(r_old[r_old != 0]).tolist()) == {int(Reason.MODEL_ERROR)}
    np.testing.assert_array_equal(r_new, fresh["reason"].values.ravel()[30:])
    n_old = int(np.count_nonzero(r_old))
    assert n_old == 2  # a = 3 with b = -0.8, 0 (the first chunk)
    assert failures(ds) == {"model_error": n_old, **failures(fresh["reason"].values.ravel()[30:])}


def test_a_file_saved_before_reasons_is_counted():
    ds = open_dataset(HERE / "data" / "sweep_v1.nc")
    assert "reason" not in ds.data_vars
    n_failed = int((ds["status"].values == 2).sum())
    assert n_failed > 0 and failures(ds) == {"model_error": n_failed}
    assert counts(ds) == {"pending": 0, "success": 78 - n_failed, "failed": n_failed}
    ax = heatmap(ds, "f", x="b", y="a")
    assert f"failed ({n_failed})" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_points_the_evaluator_did_not_run_are_run_on_resume(tmp_path):
    state = {"first": True}
    calls = []

    def sometimes(points):
        b = bowl_reasons(points)
        calls.append(points["a"].size)
        if state["first"] and points["a"][0] < -2.5:  # the first chunk leaves half of its points for later
            reason = b.reason.copy()
            reason[::2] = Reason.NOT_RUN
            return BatchResult(b.metrics, reason, b.message)
        return b

    sw = Sweep(AXES, evaluate=sometimes, metrics=["f"], chunk_size=100)
    part = sw.run(tmp_path / "s", executor="serial")
    assert counts(part)["pending"] == 50 and part.attrs["n_pending"] == 50
    state["first"] = False
    calls.clear()
    ds = sw.run(tmp_path / "s", executor="serial")
    assert calls == [100]  # the one chunk with points not run, whole
    assert counts(ds)["pending"] == 0
    np.testing.assert_array_equal(
        ds["reason"].values, Sweep(AXES, evaluate=bowl_reasons, metrics=["f"]).run()["reason"].values
    )


def test_heatmap_legend_counts_failures_by_cause():
    ds = Sweep(AXES, evaluate=bowl_reasons, metrics=["f", "g"]).run()
    ax = heatmap(ds, "f", x="a", y="b")
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "failed (24)" in labels and "  blow_up (15)" in labels and "  max_steps (9)" in labels


def test_to_dataset_with_old_status_codes_warns_and_converts():
    from aquarom.sweeps import Grid

    g = Grid.from_mapping({"a": [0.0, 1.0, 2.0]})
    with pytest.warns(AquaromDeprecationWarning):
        ds = to_dataset(g, {"f": np.array([1.0, np.nan, np.nan])}, np.array([1, 2, 0], np.int8), ["", "bad", ""])
    assert ds["reason"].values.tolist() == [Reason.SUCCESS, Reason.MODEL_ERROR, Reason.NOT_RUN]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        to_dataset(g, {"f": np.zeros(3)}, np.zeros(3, np.int16), ["", "", ""])  # reasons: no warning


def test_legacy_tuple_and_batch_result_evaluators_agree_on_status():
    a = Sweep(AXES, evaluate=bowl_batch, metrics=["f", "g"]).run()
    b = Sweep(AXES, evaluate=bowl_reasons, metrics=["f", "g"]).run()
    blow, steps = masks(a)
    np.testing.assert_array_equal(a["status"].values == 2, blow)
    np.testing.assert_array_equal(b["status"].values == 2, blow | steps)
    np.testing.assert_allclose(a["f"].values[~(blow | steps)], b["f"].values[~(blow | steps)])
    assert failures(a) == {"model_error": int(blow.sum())}
