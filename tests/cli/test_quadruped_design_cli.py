"""``aquarom quadruped sweep|optimize`` and ``actuator size`` on a design result, through real subprocesses
(issue #15): a sweep killed with SIGKILL mid-run resumes to the uninterrupted result, bad input is one
``error:`` line with exit status 2 and nothing written, the actuator sizing matches a hand computation."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import aquarom

pytest.importorskip("mujoco")

SRC = str(Path(aquarom.__file__).resolve().parents[1])
RPM = 2 * math.pi / 60


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = SRC + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["NO_COLOR"] = "1"
    return env


def _cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "aquarom.cli", *args]


def _run(*args: str, cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    return subprocess.run(_cmd(*args), capture_output=True, text=True, env=_env(), cwd=cwd, timeout=timeout)


# a 6-point grid of short runs (one measured cycle after a 0.2 s settle is not the CLI's: --cycles 1 only)
SWEEP = (
    "quadruped",
    "sweep",
    "--vary",
    "stride=0.04:0.09:6",
    "--set",
    "speed=0.1",
    "--cycles",
    "1",
    "--executor",
    "serial",
    "--chunk-size",
    "1",
    "--out",
    "s.nc",
    "--json",
)


def test_kill_minus_9_mid_sweep_then_resume_loses_nothing_and_equals_the_uninterrupted_sweep(tmp_path):
    from aquarom.quadruped.multibody.design import METRICS, GaitDesign
    from aquarom.results import Reason
    from aquarom.sweeps import open_dataset
    from aquarom.sweeps.store import ChunkStore

    store = tmp_path / "s.nc.parts"
    p = subprocess.Popen(_cmd(*SWEEP), cwd=tmp_path, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 300
    done: set[int] = set()
    while time.time() < deadline and p.poll() is None:
        if (store / "manifest.json").exists():
            try:
                done = ChunkStore.load(store).done()
            except Exception:  # the manifest being written
                done = set()
            if len(done) >= 2:
                break
        time.sleep(0.02)
    assert p.poll() is None, "the sweep ended before it could be killed: " + (
        p.stderr.read().decode() if p.stderr else ""
    )
    os.kill(p.pid, signal.SIGKILL)
    p.wait()
    assert p.stderr is not None
    p.stderr.close()
    cs = ChunkStore.load(store)
    before = sorted(cs.done())
    assert 2 <= len(before) < 6  # killed mid-run
    stored = {i: cs.read_chunk(i) for i in before}  # every stored chunk whole and readable
    assert not (tmp_path / "s.nc").exists()

    r = _run(*SWEEP, cwd=tmp_path)  # the same command again: resumes
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["points"] == 6 and summary["success"] == 6
    assert summary["run"]["points_resumed"] == len(before)  # nothing recomputed
    assert summary["run"]["points_this_run"] == 6 - len(before)
    ds = open_dataset(tmp_path / "s.nc")
    assert (ds["reason"].values == Reason.SUCCESS).all()
    for i, (metrics, reason, _) in stored.items():  # nothing lost: the stored chunks are the result's points
        assert int(reason[0]) == Reason.SUCCESS
        for k in ("speed_m_s", "peak_torque_n_m", "motor_power_w"):
            assert ds[k].values[i] == metrics[k][0]
    # and the whole result equals the uninterrupted evaluation of the grid, bit for bit
    strides = np.linspace(0.04, 0.09, 6)
    ref = GaitDesign(base={"speed": 0.1}, cycles=1)({"stride": strides})
    for k in METRICS:
        np.testing.assert_array_equal(ds[k].values, ref.metrics[k])


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("--vary", "stride=nan"), "stride"),
        (("--vary", "stride=nan,0.05"), "stride"),
        (("--vary", "duty=-0.5,0.5"), "duty"),
        (("--vary", "stride=0.05", "--set", "duty=-0.2"), "duty"),
        (("--vary", "soil=firm-mud,mars"), "mars"),
        (("--vary", "stride=0.05", "--soil", "mars"), "mars"),
        (("--vary", "gait=walk,gallop"), "gallop"),
        (("--vary", "wingspan=1:2:3"), "wingspan"),
    ],
)
def test_bad_sweep_input_is_one_error_line_exit_2_and_nothing_written(tmp_path, args, needle):
    r = _run("quadruped", "sweep", *args, "--out", "s.nc", cwd=tmp_path, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and needle in lines[0], r.stderr
    assert "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []  # nothing written: no result, no chunk store


def test_unwritable_out_is_refused_before_computing(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        outs = [str(tmp_path / "missing" / "s.nc"), str(tmp_path / "s.txt"), str(ro)]
        if not os.access(ro, os.W_OK):  # (root writes a read-only directory)
            outs.append(str(ro / "s.nc"))
        for out in outs:
            r = _run("quadruped", "sweep", "--vary", "stride=0.05", "--out", out, cwd=tmp_path, timeout=120)
            assert r.returncode == 2, r.stderr
            lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
            assert len(lines) == 1 and lines[0].startswith("error: ") and "--out" in lines[0], r.stderr
        assert list(ro.iterdir()) == []
        assert sorted(p.name for p in tmp_path.iterdir()) == ["ro"]
    finally:
        ro.chmod(0o700)


def test_bad_optimize_input_is_one_error_line(tmp_path):
    for args in (("--param", "duty=-0.5:0.5"), ("--param", "soil=0:1"), ("--target-speed", "-0.2")):
        r = _run("quadruped", "optimize", *args, cwd=tmp_path, timeout=120)
        assert r.returncode == 2, r.stderr
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("error: "), r.stderr
    assert list(tmp_path.iterdir()) == []


def _requirements(path: Path, torque: float, speed: float, rms: float) -> None:
    path.write_text(
        json.dumps(
            {
                "schema": "aquarom.quadruped.requirements/1",
                "design": {"torque_n_m": torque, "speed_rad_s": speed, "rms_torque_n_m": rms, "power_w": 1.0},
                "joints": {},
            }
        )
    )


def test_actuator_size_of_a_requirements_file_against_a_hand_computation_through_the_gearbox(tmp_path):
    # the paper's 10 W, 1120 rpm motor behind 6^3 = 216: 5.185 rpm and 18.42 N m at the joint
    w_out = 1120 * RPM / 216
    t_out = 10.0 / w_out
    for torque, speed, fits in ((12.0, 0.4, True), (12.0, 0.7, False), (25.0, 0.4, False)):
        req = tmp_path / f"req-{torque}-{speed}.json"
        _requirements(req, torque, speed, 0.5 * torque)
        r = _run(
            "quadruped", "actuator", "size", "--requirements", str(req), "--max-stages", "4", "--json", cwd=tmp_path
        )
        assert r.returncode == 0, r.stderr
        d = json.loads(r.stdout)
        m = d["at_motor"]
        i = d["ratio"]
        assert m["peak_torque_n_m"] == pytest.approx(torque / i)
        assert m["rms_torque_n_m"] == pytest.approx(0.5 * torque / i)
        assert m["peak_speed_rad_s"] == pytest.approx(speed * i)
        assert m["peak_speed_rpm"] == pytest.approx(speed * i / RPM)
        assert m["rated_power_w"] == pytest.approx(torque * speed)
        (paper,) = [c for c in d["catalogue"] if c["motor"] == "bluerobotics-table4"]
        # the 3-stage box is the only one that can fit here (2 stages: 3.07 N m; 4: 0.864 rpm)
        assert paper["feasible"] is fits
        assert (speed <= w_out and torque <= t_out) is fits
        assert paper["power_ratio"] == pytest.approx(10.0 / (torque * speed))
        if fits:
            assert d["stages"] == 3 and d["feasible"] is True


@pytest.mark.filterwarnings("ignore::aquarom.errors.PhysicalLimitWarning")
def test_optimize_writes_its_journal_and_requirements_and_resumes_without_new_evaluations(tmp_path):
    args = (
        "quadruped",
        "optimize",
        "--param",
        "stride=0.05:0.1",
        "--target-speed",
        "0.1",
        "--max-evals",
        "4",
        "--cycles",
        "1",
        "--journal",
        "opt.jsonl",
        "--requirements",
        "req.json",
        "--json",
    )
    r = _run(*args, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["metric"] == "design_cost_w" and d["direction"] == "min"
    assert 0.05 <= d["x"]["stride"] <= 0.1 and math.isfinite(d["value"])
    lines = (tmp_path / "opt.jsonl").read_text().splitlines()
    req = json.loads((tmp_path / "req.json").read_text())
    assert req["schema"] == "aquarom.quadruped.requirements/1"
    assert req["source"]["design"]["stride"] == d["x"]["stride"]
    assert req["design"]["torque_n_m"] == pytest.approx(d["design"]["torque_n_m"])
    (tmp_path / "req.json").unlink()
    r2 = _run(*args, cwd=tmp_path)  # the same journal: replayed, nothing evaluated again
    assert r2.returncode == 0, r2.stderr
    d2 = json.loads(r2.stdout)
    assert d2["x"] == d["x"] and d2["value"] == d["value"] and d2["n_evals"] == d["n_evals"]
    assert (tmp_path / "opt.jsonl").read_text().splitlines() == lines
    # the requirements file sizes with actuator size
    r3 = _run("quadruped", "actuator", "size", "--requirements", "req.json", "--json", cwd=tmp_path)
    assert r3.returncode == 0, r3.stderr
    assert json.loads(r3.stdout)["design"]["torque_n_m"] == pytest.approx(d["design"]["torque_n_m"])


@pytest.mark.dask_cluster
def test_sweep_on_a_dask_cluster_of_worker_processes_equals_the_local_evaluation(tmp_path):
    pytest.importorskip("distributed")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "sweeps"))
    from daskcluster import ProcessCluster

    from aquarom.quadruped.multibody.design import METRICS, GaitDesign
    from aquarom.sweeps import open_dataset

    with ProcessCluster(2) as cluster:
        r = _run(
            "quadruped",
            "sweep",
            "--vary",
            "stride=0.05,0.08",
            "--vary",
            "soil=firm-mud,soft-clay",
            "--set",
            "speed=0.1",
            "--cycles",
            "1",
            "--chunk-size",
            "1",
            "--executor",
            "dask",
            "--scheduler",
            cluster.address,
            "--out",
            "d.nc",
            "--json",
            cwd=tmp_path,
        )
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["run"]["executor"] == "dask" and summary["success"] == 4
    ds = open_dataset(tmp_path / "d.nc")
    st, so = np.meshgrid([0.05, 0.08], [0.0, 1.0], indexing="ij")
    ref = GaitDesign(base={"speed": 0.1}, soils=("firm-mud", "soft-clay"), cycles=1)(
        {"stride": st.ravel(), "soil": so.ravel()}
    )
    for k in METRICS:
        np.testing.assert_array_equal(ds[k].values.ravel(), ref.metrics[k])


def test_actuator_size_warns_once_about_a_bearing_limit_in_its_requirements_file(tmp_path):
    req = tmp_path / "req.json"
    _requirements(req, 12.0, 0.4, 6.0)
    doc = json.loads(req.read_text())
    doc["bearing"] = {
        "ratio_max": 3.0,
        "foot": "LF",
        "soil": "soft-clay",
        "peak_load_n": {"LF": 90.0},
        "bearing_limit_n": 30.0,
    }
    req.write_text(json.dumps(doc))
    r = _run("quadruped", "actuator", "size", "--requirements", str(req), "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stderr.count("bearing limit") == 1, r.stderr
    assert json.loads(r.stdout)["at_motor"]["peak_torque_n_m"] > 0


def test_sweep_keeps_and_shows_each_points_bearing_warning(tmp_path):
    """On soft clay every stride overloads a foot: each point's warning is in OUT and in the summary."""
    args = ["quadruped", "sweep", "--vary", "stride=0.05,0.08", "--soil", "soft-clay", "--set", "speed=0.1"]
    r = _run(
        *args, "--cycles", "1", "--executor", "serial", "--chunk-size", "1", "--out", "s.nc", "--json", cwd=tmp_path
    )
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    from aquarom.sweeps import open_dataset, warning_counts

    ds = open_dataset(tmp_path / "s.nc")
    per_point = [str(w) for w in ds["warnings"].values.ravel()]
    assert len(per_point) == 2 and all("bearing limit" in w for w in per_point), per_point
    assert summary["warned"] == 2
    assert summary["warnings"] == warning_counts(ds) and sum(summary["warnings"].values()) == 2
