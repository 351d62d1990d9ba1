"""A sweep killed with SIGKILL at seeded random moments, several times, then finished: nothing lost,
no chunk half-written, and the result equal to an uninterrupted sweep."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from aquarom.results import Reason
from aquarom.sweeps import Sweep
from aquarom.sweeps.store import ChunkStore

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from toymodels import bowl_batch  # noqa: E402


def test_kill_minus_9_at_random_moments_then_resume_to_the_uninterrupted_result(tmp_path):
    store = tmp_path / "s"
    log = tmp_path / "log.txt"
    log.write_text("")
    env = {**os.environ, "TOY_SLEEP": "0.05", "TOY_LOG": str(log)}
    script = str(HERE / "run_toy_sweep.py")
    rng = np.random.default_rng(7)
    done_counts = []
    for _ in range(4):
        p = subprocess.Popen(
            [sys.executable, script, str(store), "serial"],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        seen = len(log.read_text().splitlines())
        deadline = time.time() + 60
        while len(log.read_text().splitlines()) == seen and time.time() < deadline and p.poll() is None:
            time.sleep(0.005)  # until this run evaluates its first chunk
        time.sleep(float(rng.uniform(0.0, 0.4)))  # then a random moment of the run
        if p.poll() is None:
            os.kill(p.pid, signal.SIGKILL)
        p.wait()
        cs = ChunkStore.load(store)  # opens after every kill
        done = sorted(cs.done())
        for i in done:  # every stored chunk whole and readable (none half-written)
            cs.read_chunk(i)
        done_counts.append(len(done))
    assert done_counts == sorted(done_counts)  # nothing stored was lost by a later kill
    print("chunks stored after each kill:", done_counts)
    assert done_counts[-1] < 33  # each kill came mid-run (33 chunks in all)
    r = subprocess.run(
        [sys.executable, script, str(store), "serial"],
        env={**env, "TOY_SLEEP": "0"},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    m, reason, _ = ChunkStore.load(store).assemble()
    assert (reason != Reason.NOT_RUN).all()
    ref = Sweep(
        {"a": np.linspace(-3, 3, 31), "b": np.linspace(-4, 0, 21)},
        evaluate=bowl_batch,
        metrics=["f", "g"],
        chunk_size=20,
    ).run()
    np.testing.assert_array_equal(np.asarray(ref["reason"].values).ravel(), reason)
    np.testing.assert_allclose(np.asarray(ref["f"].values).ravel(), m["f"], equal_nan=True)
