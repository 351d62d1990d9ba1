"""Guards of the multibody run: memory and minimum duration before the run, the bearing limit after it,
Ctrl-C keeping what was computed (in the library and through the CLI, a real SIGINT)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import aquarom
from aquarom.errors import ParameterError, PhysicalLimitWarning
from aquarom.quadruped.multibody import StepOptions, simulate
from aquarom.quadruped.soil import SOIL_PRESETS, TIP_AREA
from aquarom.results import Reason


@pytest.mark.parametrize("kw", [{"duration": 1e9}, {"cycles": 10**9}, {"duration": 1e6}])
def test_a_run_too_large_for_memory_is_refused_before_it_starts(walk_gait, kw):
    t0 = time.perf_counter()
    with pytest.raises(ParameterError, match=r"would record about [\d.]+ (GiB|TiB).*limit of 2 GiB.*shorter") as exc:
        simulate("paper", walk_gait, **kw)
    assert time.perf_counter() - t0 < 5.0  # refused from the estimate, nothing allocated or stepped
    assert next(iter(kw)) in str(exc.value)


def test_a_coarser_log_step_is_the_stated_remedy(walk_gait):
    """The estimate follows the output step: the message's remedy (a larger log_dt) does reduce it."""
    from aquarom.quadruped.multibody.sim import SAMPLE_BYTES, STEP_BYTES

    n_steps = (0.5 + 1e5) / 1e-3
    fine = n_steps * STEP_BYTES + n_steps / 10 * SAMPLE_BYTES
    coarse = n_steps * STEP_BYTES + n_steps / 1000 * SAMPLE_BYTES
    assert coarse < fine


def test_a_run_shorter_than_one_logged_sample_is_refused(walk_gait):
    with pytest.raises(ParameterError, match=r"duration = 0.001 is too short.*log_dt = 0.01"):
        simulate("paper", walk_gait, duration=1e-3)


def test_bearing_limit_in_summary_and_warning(walking_run):
    """Soft clay bears 6 s_u = 90 kPa on the tip area (68 N); the walking feet exceed it: the summary
    says by how much, consistent with the logged normal forces."""
    s = walking_run.summary()
    limit = TIP_AREA * SOIL_PRESETS["soft-clay"].bearing_pressure
    assert s["bearing_limit_n"] == pytest.approx(limit)
    peak = float(np.max(walking_run.foot_array("normal")))
    assert s["peak_foot_load_n"] == pytest.approx(peak)
    assert s["bearing_limit_ratio_max"] == pytest.approx(peak / limit)
    env = walking_run.envelope().to_dict()
    assert env["bearing"]["exceeded"] is (peak > limit)
    assert env["bearing"]["foot"] in ("LF", "RF", "LH", "RH")


def test_firm_mud_walk_warns_naming_foot_load_limit_and_soil(walk_gait):
    """The paper's firm mud bears 26.2 N; a quarter of the underwater weight already presses 26.5 N."""
    with pytest.warns(
        PhysicalLimitWarning, match=r"foot (LF|RF|LH|RH)'s load peaks at [\d.]+ N.*F_limit = 26.2 N of soil 'firm_mud'"
    ):
        r = simulate("paper", walk_gait, soil="firm-mud", duration=0.3)
    assert r.summary()["bearing_limit_ratio_max"] > 1


def test_a_soil_that_bears_the_load_does_not_warn(still_gait):
    import warnings

    strong = SOIL_PRESETS["soft-clay"].replace(bearing_pressure=1e7)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PhysicalLimitWarning)
        r = simulate("paper", still_gait, soil=strong, duration=0.1, ramp_time=0.0)
    assert r.summary()["bearing_limit_ratio_max"] < 1


def test_interrupt_keeps_the_samples_computed_so_far(walk_gait):
    """A KeyboardInterrupt inside the loop (here from the progress callback, as Ctrl-C would land)
    ends the run as ``interrupted``, with every sample logged before it."""
    seen = []

    def progress(frac: float) -> None:
        seen.append(frac)
        if frac > 0.3:
            raise KeyboardInterrupt

    r = simulate("paper", walk_gait, soil="soft-clay", duration=2.0, progress=progress)
    assert r.reason is Reason.INTERRUPTED and r.status == "failed"
    assert r.message.startswith("interrupted at t = ")
    assert 0.3 * 2.5 <= r.t[-1] < 2.5  # stopped part-way, after the 30% mark
    assert len(r.t) == int(round(r.t[-1] / 0.01)) + 1  # every logged sample up to there, none half-written
    assert np.all(np.isfinite(r.states))
    df = r.to_pandas()
    assert len(df) == len(r.t)


def _src_env() -> dict[str, str]:
    env = dict(os.environ)
    src = str(Path(aquarom.__file__).resolve().parents[1])
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    return env


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_ctrl_c_writes_the_partial_result_and_says_where(tmp_path):
    out = tmp_path / "run.csv"
    p = subprocess.Popen(
        [sys.executable, "-c", "import sys; from aquarom.cli import main; sys.exit(main())"]
        + ["quadruped", "simulate", "--soil", "soft-clay", "--duration", "600", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_src_env(),
    )
    try:
        seen = ""
        deadline = time.monotonic() + 240
        while "Ctrl-C" not in seen:  # the loop's start marker, not a blind sleep
            ch = p.stderr.read(1)
            assert ch or p.poll() is None, f"exited before walking: {seen}"
            seen += ch
            assert time.monotonic() < deadline, "no start marker"
        time.sleep(0.5)
        p.send_signal(signal.SIGINT)
        _, rest = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            p.kill()
    err = seen + rest
    assert p.returncode == 130, err
    assert "Traceback" not in err
    line = [ln for ln in err.splitlines() if ln.startswith("interrupted at t = ")]
    assert line and f"partial result written to {out}" in line[0], err
    t_end = float(line[0].split("t = ")[1].split(" s")[0])
    import pandas as pd

    df = pd.read_csv(out)
    assert 0 < t_end < 600.5
    assert df["time_s"].iloc[-1] == pytest.approx(t_end, abs=1e-3)
    assert len(df) > 10


def test_interrupted_result_keeps_its_reason_in_json(walk_gait):
    def progress(frac: float) -> None:
        if frac > 0.2:
            raise KeyboardInterrupt

    r = simulate("paper", walk_gait, soil="soft-clay", duration=1.0, solver=StepOptions(log_dt=0.02), progress=progress)
    from aquarom.results import SimResult

    back = SimResult.from_json_dict(r.to_json_dict())
    assert back.reason is Reason.INTERRUPTED and len(back.t) == len(r.t)


def test_requirements_from_a_run_beyond_the_bearing_limit_warn_when_read(walking_run, tmp_path):
    """The envelope file carries the bearing block; sizing an actuator from it says the soil did not hold."""
    from aquarom.quadruped.actuator import load_requirements

    path = walking_run.envelope().to_json(tmp_path / "req.json")
    b = walking_run.bearing()
    assert b["ratio_max"] > 1  # soft clay under the walking robot: the case this test is about
    with pytest.warns(PhysicalLimitWarning, match=rf"foot {b['foot']} loaded soil 'soft_clay' .* x its bearing limit"):
        doc = load_requirements(path)
    assert doc["bearing"]["exceeded"] is True


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_a_gait_returning_non_finite_targets_is_bad_input_not_a_failed_run(walk_gait, value):
    class Broken:
        period = walk_gait.period

        def foot_positions(self, t, scale=1.0):
            p = walk_gait.foot_positions(t, scale)
            p[-1, 2, 1] = value
            return p

        def stance_point(self):
            return walk_gait.stance_point()

    with pytest.raises(ParameterError, match=r"gait.foot_positions\(t\) returned NaN or inf at gait time t = [\d.]+ s"):
        simulate("paper", Broken(), duration=0.2)
