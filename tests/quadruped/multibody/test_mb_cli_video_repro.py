"""CLI, video and reproduction provider."""

from __future__ import annotations

import json

import numpy as np
import pytest

from aquarom.claims import VERDICTS

pytest.importorskip("mujoco")


def test_cli_simulate_json(cli, tmp_path):
    env = tmp_path / "req.json"
    out = cli.json(
        "quadruped",
        "simulate",
        "--soil",
        "soft-clay",
        "--duration",
        "3.3",
        "--envelope",
        str(env),
        "--out",
        str(tmp_path / "ts.csv"),
    )
    assert out["soil"] == "soft_clay"
    s = out["summary"]
    for k in (
        "walking_speed_m_s",
        "peak_joint_speed_rad_s",
        "peak_joint_torque_n_m",
        "max_penetration_m",
        "max_closure_error_m",
        "real_time_factor",
        "underwater_weight_n",
    ):
        assert isinstance(s[k], float)
    assert s["max_penetration_m"] < s["plane_depth_m"]
    assert out["design"]["torque_n_m"] == pytest.approx(max(j["peak_torque_n_m"] for j in out["joints"].values()))
    doc = json.loads(env.read_text())
    assert doc["design"]["torque_n_m"] == pytest.approx(out["design"]["torque_n_m"])
    import pandas as pd

    df = pd.read_csv(tmp_path / "ts.csv", index_col=0)
    assert "LF_q2_torque" in df.columns and len(df) > 100


def test_cli_speed_option_sets_stride(cli):
    out = cli.json("quadruped", "simulate", "--soil", "soft-clay", "--duration", "3.2", "--speed", "0.1")
    assert out["stride_amplitude_m"] == pytest.approx(0.1 * np.pi / 8)


@pytest.mark.parametrize(
    "args, match",
    [
        (["--soil", "lava"], "unknown soil"),
        (["--duration", "0"], "duration"),
        (["--video", "x.avi"], "extension"),
        (["--contact", "magic"], "contact"),
        (["--trajectory", "nope"], "foot trajectory"),
        (["--contact", "explicit"], "stability limit"),
        (["--duration", "2"], "too short"),
        (["--dt", "0.01"], "dt"),
    ],
)
def test_cli_bad_input(cli, args, match):
    code, out, err = cli("quadruped", "simulate", *args)
    assert code == 2
    assert match in err and "Traceback" not in err


def test_video_matplotlib(tmp_path, walking_run):
    from PIL import Image

    from aquarom.quadruped.multibody import write_video

    info = write_video(walking_run, tmp_path / "g.gif", backend="matplotlib", max_frames=4, width=320, height=180)
    assert info["backend"] == "matplotlib" and info["frames"] == 4
    im = Image.open(tmp_path / "g.gif")
    assert im.n_frames == 4 and im.size == (320, 180)


_MUJOCO_VIDEO = """
import json, sys
from aquarom.quadruped.multibody import StepOptions, gait_from_preset, simulate, write_video
g = gait_from_preset("walk_demo")
r = simulate("paper", g, soil="soft_clay", duration=3 * g.period + 0.02, solver=StepOptions(dt=1e-3, log_dt=0.005))
r.raise_for_status()
print(json.dumps(write_video(r, sys.argv[1], backend="auto", max_frames=3, width=160, height=90)))
"""


def test_video_mujoco_backend_in_its_own_process(tmp_path):
    """MuJoCo's offscreen renderer in a fresh process, as the CLI renders. A failing GL context aborts
    the process in C (no Python exception): once, late in a whole-suite run, ``mujoco.MjrContext``
    aborted there (Mesa's software GL, in a process that had JIT-compiled many numba kernels), while
    the same test passes alone and after each test file before it, and a second whole run passed it;
    in its own process such an abort fails this test instead of killing the suite."""
    import json
    import subprocess
    import sys

    out = tmp_path / "m.gif"
    r = subprocess.run([sys.executable, "-c", _MUJOCO_VIDEO, str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    info = json.loads(r.stdout.strip().splitlines()[-1])
    # offscreen GL if available, otherwise the documented fallback
    assert info["backend"] in ("mujoco", "matplotlib") and info["frames"] == 3
    if info["backend"] == "matplotlib":
        assert info["fallback_reason"]
    from PIL import Image

    assert Image.open(out).n_frames == 3


def test_reproduce_quick(tmp_path):
    from aquarom.claims import ClaimRegistry, Context
    from aquarom.quadruped.multibody.reproduce import reproduce
    from aquarom.refs import QUADRUPED

    assert isinstance(reproduce, ClaimRegistry) and reproduce.paper is QUADRUPED
    assert reproduce.ids() == [
        "quadruped.mb.speed.table3",
        "quadruped.mb.speed.stride_for_0.2",
        "quadruped.mb.omega2",
        "quadruped.mb.torque_q2",
        "quadruped.mb.max_penetration",
        "quadruped.mb.hydro_negligible",
        "quadruped.mb.design.smallest_motor",
        "quadruped.mb.native_contact",
    ]
    sec = reproduce(Context(tmp_path, quick=True))
    assert not sec.errors, sec.errors
    assert sec.key == "quadruped.multibody" and sec.paper == QUADRUPED.file
    ids = [c.id for c in sec.claims]
    assert ids == reproduce.ids()
    assert len(ids) == len(set(ids)) and all(i.startswith("quadruped.mb.") for i in ids)
    by = {c.id: c for c in sec.claims}
    # the paper's Table 3 stride cannot give 0.2 m/s: derived status, with the evidence
    assert by["quadruped.mb.speed.table3"].status == "differs"
    assert abs(by["quadruped.mb.speed.table3"].our_value) < 0.01
    assert by["quadruped.mb.max_penetration"].status == "reproduced"
    for c in sec.claims:
        assert c.status in VERDICTS
        if c.status == "differs":
            assert c.explanation
    assert (tmp_path / "quadruped_mb_requirements.json").exists()
    assert (tmp_path / "figures" / "quadruped_mb_envelope.png").exists()
    # the smallest motor per soil, the runs, the hydrodynamic terms and the standing checks; quick: no convergence
    assert len(sec.tables) == 4 and sec.notes


def test_reproduce_one_claim_runs_only_what_it_needs(tmp_path):
    """One claim id: its function and the runs it uses (three gaits, no standing checks, no material)."""
    from aquarom.claims import Context
    from aquarom.quadruped.multibody.reproduce import reproduce

    ctx = Context(tmp_path, quick=True)
    sec = reproduce.run(ctx, only=["quadruped.mb.omega2"])
    assert [c.id for c in sec.claims] == ["quadruped.mb.omega2"] and not sec.errors
    assert sorted(k for k in ctx._memo if k.startswith("quadruped.mb:run")) == [
        "quadruped.mb:run:firm_mud:speed",
        "quadruped.mb:run:firm_mud:table3",
        "quadruped.mb:run:soft_clay:speed",
    ]
    assert "quadruped.mb:standing" not in ctx._memo and not sec.figures


def test_cli_size_reads_requirements(cli, tmp_path):
    env = tmp_path / "req.json"
    cli.json("quadruped", "simulate", "--soil", "soft-clay", "--duration", "3.3", "--envelope", str(env))
    out = cli.json("quadruped", "actuator", "size", "--requirements", str(env))

    def torque(design):  # the sizing command's own output: either unit-suffix spelling (renamed in 0.2)
        return design["torque_n_m"] if "torque_n_m" in design else design["torque_N_m"]

    doc = json.loads(env.read_text())
    assert torque(out["design"]) == pytest.approx(doc["design"]["torque_n_m"])
    # same answer as the seabed-legs sizing command given the design point
    code, o, e = cli(
        "quadruped",
        "actuator",
        "size",
        "--torque",
        str(doc["design"]["torque_n_m"]),
        "--speed-rpm",
        str(doc["design"]["speed_rpm"]),
        "--json",
    )
    assert code == 0
    assert json.loads(o)["stages"] == out["stages"]
    bad = tmp_path / "bad.json"
    bad.write_text('{"schema": "x"}')
    code, o, e = cli("quadruped", "actuator", "size", "--requirements", str(bad))
    assert code == 2 and "schema" in e
