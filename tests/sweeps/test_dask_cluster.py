"""Swimmer sweeps on a real Dask cluster: scheduler and workers as separate processes (issue #17).

Each cluster is ``dask scheduler`` + two ``dask worker --nthreads 1 --no-nanny`` processes on
127.0.0.1 (free ports, no dashboard, see ``daskcluster.py``), started and stopped by the test;
the workers run in their own scratch directory with only the library on ``PYTHONPATH``. Checked
through the Python API and through ``aquarom swimmer sweep --scheduler`` in a subprocess:

* the distributed result equals the local one bit for bit (metrics, reasons, messages);
* ``kill -9`` of one worker mid-sweep loses nothing: the sweep finishes on the other worker;
* a sweep interrupted locally resumes on the cluster, and the other way round.

The quadruped has no sweep evaluator and no optimisation runs on Dask, so the swimmer is the
only model covered here.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from daskcluster import ProcessCluster, worker_env  # noqa: E402

distributed = pytest.importorskip("distributed")
xr = pytest.importorskip("xarray")

from aquarom.sweeps import Axis, ChunkStore, DaskExecutor, Grid, Sweep  # noqa: E402
from aquarom.swimmer.workbench.evaluators import SwimEvaluator  # noqa: E402
from aquarom.swimmer.workbench.model import base_gait, base_params, resolve  # noqa: E402

pytestmark = pytest.mark.dask_cluster

AQUAROM = str(Path(sys.executable).with_name("aquarom"))
#: the issue's period x duty sweep, shrunk; theta_max beyond a lowered joint limit adds failed points
#: (reason bad_input, with a message) so that reasons and messages are compared too
VARY = ["--vary", "period=0.25:5:16", "--vary", "theta_max_deg=20:89:8", "--set", "joint_limit=1.0"]
CLI_ARGS = [*VARY, "--strokes", "6", "--chunk-size", "4"]  # 128 points, 32 chunks
TIMEOUT = 120


def api_sweep(strokes: int = 6) -> Sweep:
    """The API twin of the CLI sweep: 8 x 6 points (period x theta_max), chunks of 4."""
    g, p = base_gait("rowing", []), base_params("trident", ["joint_limit=1.0"])
    t = (resolve("period", g, p), resolve("theta_max_deg", g, p))
    ev = SwimEvaluator(g, p, t, strokes=strokes, threads=1)
    grid = Grid((Axis("period", np.linspace(0.25, 5.0, 8), "s"), Axis("theta_max", np.radians(np.linspace(20, 89, 6)))))
    return Sweep(grid, evaluate=ev, metrics=list(ev.metrics), inputs=ev.describe(), chunk_size=4)


def assert_same(a, b) -> None:
    """Every variable of two sweep datasets equal bit for bit (NaNs included); the run record may differ."""
    assert sorted(a.data_vars) == sorted(b.data_vars)
    for k in a.data_vars:
        va, vb = np.asarray(a[k].values), np.asarray(b[k].values)
        assert va.dtype == vb.dtype and va.shape == vb.shape, k
        if va.dtype.kind in "fiub":
            assert va.tobytes() == vb.tobytes(), f"{k} differs"
        else:
            assert va.tolist() == vb.tolist(), f"{k} differs"
    assert int((a["reason"].values != 0).sum()) > 0  # the grid has failed points: reasons were compared


@pytest.fixture(scope="module")
def local_ref():
    """The local (thread executor) result, computed first: it also warms numba's cache (in the
    library's __pycache__, shared by the workers), so that no worker spends ~25 s compiling."""
    return api_sweep().run(executor="threads", workers=2)


@pytest.fixture(scope="module")
def cli_ref(tmp_path_factory, local_ref):
    out = tmp_path_factory.mktemp("cli") / "local.nc"
    run_cli(out, "--executor", "threads")
    return xr.load_dataset(out)


@pytest.fixture
def cluster(local_ref):
    with ProcessCluster(2, timeout=60) as c:
        yield c


def cli(out: Path, *extra: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [AQUAROM, "swimmer", "sweep", *CLI_ARGS, "--out", str(out), "--json", *extra],
        env=worker_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=out.parent,
    )


def run_cli(out: Path, *extra: str) -> str:
    p = cli(out, *extra)
    try:
        so, se = p.communicate(timeout=TIMEOUT)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=10)
    assert p.returncode == 0, se[-3000:]
    return so


def wait_for_chunks(store: Path, n: int, proc: subprocess.Popen[str] | None = None) -> int:
    """Block until ``store`` holds at least ``n`` chunk files; return how many it holds."""
    deadline = time.monotonic() + TIMEOUT
    while time.monotonic() < deadline:
        chunks = store / "chunks"
        k = len(list(chunks.glob("c*.npz"))) if chunks.is_dir() else 0
        if k >= n:
            return k
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the sweep ended before {n} chunks were stored: {proc.stderr.read()[-2000:]}")  # type: ignore[union-attr]
        time.sleep(0.005)
    raise TimeoutError(f"{store}: fewer than {n} chunks after {TIMEOUT} s")


# -- (a) the distributed result is the local one ------------------------------------------------------


def test_api_cluster_equals_local(cluster, local_ref, tmp_path):
    ds = api_sweep().run(tmp_path / "s", scheduler=cluster.address)
    assert_same(ds, local_ref)
    assert '"executor": "dask"' in ds.attrs["run_json"]


def test_cli_cluster_equals_local(cluster, cli_ref, tmp_path):
    out = tmp_path / "dist.nc"
    run_cli(out, "--scheduler", cluster.address)
    assert_same(xr.load_dataset(out), cli_ref)


# -- (b) a worker killed mid-sweep loses nothing --------------------------------------------------------


def test_api_worker_killed_mid_sweep(cluster, local_ref, tmp_path):
    killed = []

    def on(pr) -> None:
        if pr.done > pr.resumed and not killed:  # the first chunk is stored, the rest are out or queued
            cluster.kill_worker(0)
            killed.append(pr.done)

    with distributed.Client(cluster.address, timeout="30s") as client:
        ex = DaskExecutor(client=client)
        ds = api_sweep().run(tmp_path / "s", executor=ex, progress=on)
        assert len(client.nthreads()) == 1  # the kill took: one worker left
    assert killed and killed[0] < local_ref.attrs["n_points"]
    assert_same(ds, local_ref)


def test_cli_worker_killed_mid_sweep(cluster, cli_ref, tmp_path):
    out = tmp_path / "dist.nc"
    p = cli(out, "--scheduler", cluster.address)
    try:
        at_kill = wait_for_chunks(tmp_path / "dist.nc.parts", 1, p)
        cluster.kill_worker(1)
        so, se = p.communicate(timeout=TIMEOUT)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=10)
    assert p.returncode == 0, se[-3000:]
    assert at_kill < 32, "the sweep finished before the kill: make it longer"
    assert_same(xr.load_dataset(out), cli_ref)


def test_api_worker_joining_mid_sweep_gets_chunks(local_ref, tmp_path):
    with ProcessCluster(1, timeout=60) as cluster, distributed.Client(cluster.address, timeout="30s") as client:
        ex = DaskExecutor(client=client, refresh_s=0.0)
        assert ex.max_inflight == 2

        def on(pr) -> None:
            if pr.done > pr.resumed and len(cluster.workers) == 1:
                cluster.add_worker("late")
                client.wait_for_workers(2, timeout=60)

        with distributed.get_task_stream(client) as ts:
            ds = api_sweep().run(tmp_path / "s", executor=ex, progress=on)
        assert ex.max_inflight == 4 and ex.describe()["workers"] == 2  # the executor followed the cluster
        assert len({t["worker"] for t in ts.data}) == 2  # and the late worker ran chunks
    assert_same(ds, local_ref)


# -- (c) local <-> cluster resumption --------------------------------------------------------------------


def test_api_local_then_cluster_and_back(cluster, local_ref, tmp_path):
    sw = api_sweep()
    part = sw.run(tmp_path / "a", executor="threads", workers=2, max_chunks=5)
    assert int(part.attrs["n_pending"]) > 0
    ds = sw.run(tmp_path / "a", scheduler=cluster.address)
    assert '"points_resumed": 20' in ds.attrs["run_json"]
    assert_same(ds, local_ref)

    part = sw.run(tmp_path / "b", scheduler=cluster.address, max_chunks=5)
    assert len(ChunkStore.load(tmp_path / "b").done()) == 5
    ds = sw.run(tmp_path / "b", executor="threads", workers=2)
    assert '"points_resumed": 20' in ds.attrs["run_json"]
    assert_same(ds, local_ref)


@pytest.mark.parametrize("first", ["local", "cluster"])
def test_cli_interrupted_resumes_on_the_other_side(cluster, cli_ref, tmp_path, first):
    out = tmp_path / "r.nc"
    here, there = ["--executor", "threads"], ["--scheduler", cluster.address]
    a, b = (here, there) if first == "local" else (there, here)
    p = cli(out, *a)
    try:
        wait_for_chunks(tmp_path / "r.nc.parts", 2, p)
        os.kill(p.pid, signal.SIGINT)  # Ctrl-C: finished chunks stay in OUT.parts
        p.communicate(timeout=TIMEOUT)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=10)
    assert p.returncode == 130 and not out.exists()
    stored = len(ChunkStore.load(tmp_path / "r.nc.parts").done())
    assert 2 <= stored < 32
    summary = json.loads(run_cli(out, *b))
    assert summary["run"]["points_resumed"] == 4 * stored  # nothing stored was recomputed
    assert_same(xr.load_dataset(out), cli_ref)
