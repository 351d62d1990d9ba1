"""A point's warnings (a batch's ``info["warnings"]``) survive a chunk, the durable store, a resume and a file."""

from __future__ import annotations

import numpy as np

from aquarom.results import BatchResult, Reason
from aquarom.sweeps import ChunkStore, Sweep, open_dataset, save_dataset
from aquarom.sweeps.engine import evaluate_chunk, point_warnings
from aquarom.sweeps.output import dataset_from_store

AXES = {"a": np.linspace(0.0, 5.0, 6), "b": np.array([0.0, 1.0])}


def warning_eval(points):
    """Metric ``y = a + b``; every point with ``a > 2.5`` warns (as the multibody design evaluator records it)."""
    a, b = np.asarray(points["a"], float), np.asarray(points["b"], float)
    ws = [
        {
            "index": i,
            "point": {"a": float(a[i])},
            "category": "aquarom.errors.PhysicalLimitWarning",
            "message": f"a={a[i]:g} hot",
        }
        for i in range(a.size)
        if a[i] > 2.5
    ]
    info = {"warnings": ws} if ws else {}
    return BatchResult({"y": a + b}, np.full(a.size, Reason.SUCCESS, np.int16), ("",) * a.size, info=info)


def _quiet(points):
    a = np.asarray(points["a"], float)
    return BatchResult({"y": 0.0 * a}, np.full(a.size, Reason.SUCCESS, np.int16), ("",) * a.size)


def expected(ds):
    """The warning text each grid point should carry."""
    a = np.broadcast_to(ds["a"].values[:, None], ds["y"].shape)
    return np.where(a > 2.5, np.vectorize(lambda v: f"PhysicalLimitWarning: a={v:g} hot")(a), "")


def test_point_warnings_put_indexed_records_on_their_point_and_others_on_all():
    got = point_warnings({"warnings": [{"index": 1, "message": "m1"}, "call-wide", {"index": 1, "message": "m1"}]}, 3)
    assert got == ["call-wide", "m1; call-wide", "call-wide"]
    assert point_warnings({}, 2) == ["", ""]


def test_a_chunk_carries_each_points_warning():
    axes = tuple((k, v) for k, v in AXES.items())
    res = evaluate_chunk(warning_eval, ("y",), axes, 4, 10)  # flat points 4..9: a = 2, 2, 3, 3, 4, 4
    hot = [f"PhysicalLimitWarning: a={v} hot" for v in (3, 3, 4, 4)]
    assert list(res.warnings) == ["", "", *hot]


def test_warnings_survive_the_store_a_resume_and_a_file(tmp_path):
    store = tmp_path / "s.sweep"
    sw = Sweep(AXES, warning_eval, ["y"], chunk_size=4)
    partial = sw.run(store, executor="serial", max_chunks=2)  # 8 of 12 points, then "interrupted"
    assert int((partial["reason"].values == Reason.NOT_RUN).sum()) == 4
    cs = ChunkStore.load(store)
    assert sorted(cs.done()) == [0, 1]
    assert list(cs.read_warnings(1))[2:] == ["PhysicalLimitWarning: a=3 hot"] * 2  # points 6, 7: a = 3

    calls = []

    def counting(points):
        calls.append(len(points["a"]))
        return warning_eval(points)

    ds = Sweep(AXES, counting, ["y"], chunk_size=4).run(store, executor="serial")
    assert calls == [4]  # the resume computed only the last chunk; the first two came from the store
    want = expected(ds)
    assert (ds["warnings"].values == want).all()
    assert (want != "").sum() == 6
    assert (dataset_from_store(store)["warnings"].values == want).all()
    out = tmp_path / "s.nc"
    save_dataset(ds, out)
    assert (open_dataset(out)["warnings"].values.astype(str) == want).all()


def test_a_sweep_without_warnings_has_an_empty_warnings_variable(tmp_path):
    ds = Sweep(AXES, _quiet, ["y"], chunk_size=5).run(tmp_path / "q.sweep", executor="serial")
    assert ds["warnings"].shape == ds["y"].shape and (ds["warnings"].values == "").all()
