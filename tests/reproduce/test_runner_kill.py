"""A reproduction run killed with SIGKILL at random moments, or stopped with Ctrl-C, loses nothing.

Real subprocesses (the aquarom CLI with the two fake providers of ``_fake_providers``); after each
kill the directory is whole and consistent (``_outdir.check``), holds every claim of the previous
complete run, and a rerun with ``--resume`` computes only what no record holds.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ._fake_providers import child_argv
from ._outdir import check

SRC = Path(__file__).resolve().parents[2] / "src"
FUNCTIONS = {"fake_a", "fake_b", "fake_c", "fake_material", "other_x", "other_y"}


def _env(log: Path, **extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["FAKE_LOG"] = str(log)
    env.pop("FAKE_FAIL", None)
    env.update(extra)
    return env


def _lines(log: Path) -> list[str]:
    return log.read_text().splitlines() if log.exists() else []


def _wait_for(log: Path, n: int, proc: subprocess.Popen, timeout: float = 120.0) -> None:
    t0 = time.monotonic()
    while len(_lines(log)) < n and proc.poll() is None:
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"no progress: {_lines(log)}")
        time.sleep(0.02)


def _recorded(out: Path) -> set[str]:
    state = json.loads((out / "run.json").read_text())
    return {r["entry"] for s in state["sections"] for r in s["records"]}


@pytest.mark.slow
def test_sigkill_at_random_moments_keeps_whole_output_and_resume_finishes(tmp_path):
    out, log = tmp_path / "results", tmp_path / "calls.log"
    done = subprocess.run(
        child_argv("reproduce", "all", "--out", str(out)), env=_env(log), capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    previous = {c["id"] for c in check(out)}
    rng = random.Random(20261217)
    for _ in range(4):
        log.unlink(missing_ok=True)
        proc = subprocess.Popen(
            child_argv("reproduce", "all", "--out", str(out)),
            env=_env(log, FAKE_SLEEP="0.3", FAKE_VALUE="9.0", FAKE_FIG_TAG=f"t{rng.randrange(1000)}"),
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        _wait_for(log, rng.randrange(0, 2 * len(FUNCTIONS)), proc)  # a function starting or finishing
        time.sleep(rng.uniform(0.0, 0.35))  # then anywhere: inside it, or in the commit after it
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        claims = check(out, killed=True)
        assert previous <= {c["id"] for c in claims}  # nothing of the previous run lost
    recorded = _recorded(out)
    log.unlink(missing_ok=True)
    rerun = subprocess.run(
        child_argv("reproduce", "all", "--out", str(out), "--resume"),
        env=_env(log, FAKE_VALUE="9.0"),
        capture_output=True,
        text=True,
    )
    assert rerun.returncode == 0, rerun.stderr
    started = {ln for ln in _lines(log) if not ln.endswith(" done")}
    assert started == FUNCTIONS - recorded  # what a record holds is not computed again
    claims = check(out)
    assert {c["id"] for c in claims} == previous


@pytest.mark.slow
def test_ctrl_c_exits_130_and_says_what_was_kept(tmp_path):
    out, log = tmp_path / "results", tmp_path / "calls.log"
    proc = subprocess.Popen(
        child_argv("reproduce", "all", "--out", str(out)),
        env=_env(log, FAKE_SLEEP="0.5"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _wait_for(log, 5, proc)  # fake_a and fake_b done, fake_c running
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert "interrupted" in stderr and "--resume" in stderr and str(out / "results.json") in stderr.replace("\n", "")
    claims = check(out)
    assert {"fake.a", "fake.b", "fake.b2"} <= {c["id"] for c in claims}
    assert f"keeps {len(claims)} claims" in stderr
    log.unlink()
    rerun = subprocess.run(
        child_argv("reproduce", "all", "--out", str(out), "--resume"), env=_env(log), capture_output=True, text=True
    )
    assert rerun.returncode == 0, rerun.stderr
    started = {ln for ln in _lines(log) if not ln.endswith(" done")}
    assert not started & {"fake_a", "fake_b"}
    assert len(check(out)) == 6


def test_cli_refuses_a_foreign_results_json(tmp_path):
    out = tmp_path / "theirs"
    out.mkdir()
    (out / "results.json").write_text('{"accuracy": 0.93}\n')
    r = subprocess.run(
        child_argv("reproduce", "fake", "--out", str(out)),
        env=_env(tmp_path / "log"),
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and "results.json" in lines[0], r.stderr
    assert (out / "results.json").read_text() == '{"accuracy": 0.93}\n'
    assert sorted(p.name for p in out.iterdir()) == ["results.json"]
    assert not (tmp_path / "log").exists()  # nothing ran


def test_cli_merge_reports_what_out_holds(tmp_path):
    out, log = tmp_path / "results", tmp_path / "calls.log"
    a = subprocess.run(
        child_argv("reproduce", "fake", "--out", str(out), "--json"), env=_env(log), capture_output=True, text=True
    )
    b = subprocess.run(
        child_argv("reproduce", "other", "--out", str(out), "--json"), env=_env(log), capture_output=True, text=True
    )
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    ja, jb = json.loads(a.stdout), json.loads(b.stdout)
    assert ja["claims"] == 4 and jb["claims"] == 2
    assert jb["out_claims"] == 6 and jb["out_sections"] == ["fake", "other"]
    c = subprocess.run(
        child_argv("reproduce", "all", "--out", str(out), "--resume", "--json"),
        env=_env(log),
        capture_output=True,
        text=True,
    )
    jc = json.loads(c.stdout)
    assert sorted(jc["resumed"]) == sorted(f"{'fake' if f.startswith('fake') else 'other'}:{f}" for f in FUNCTIONS)
    assert jc["claims"] == 6
    check(out)


if sys.platform == "win32":  # pragma: no cover
    pytestmark = pytest.mark.skip("POSIX signals")
