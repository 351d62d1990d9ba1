"""``aquarom swimmer`` commands: JSON parsed and checked against the Python API, --set, files, errors."""

from __future__ import annotations

import math

import pytest

from aquarom.swimmer import GAITS, METRICS, TRIDENT, simulate


def test_simulate_json_matches_api(cli):
    d = cli.json(
        "swimmer",
        "simulate",
        "--model",
        "pf",
        "--gait",
        "sinusoid",
        "--strokes",
        "3",
        "--set",
        "theta_max_deg=30",
        "--set",
        "period=2",
    )
    assert d["status"] == "success" and set(METRICS) <= set(d["metrics"])
    assert d["gait"]["theta_max"] == pytest.approx(math.radians(30)) and d["gait"]["period"] == 2.0
    want = simulate(TRIDENT, GAITS["sinusoid"].replace(theta_max=math.radians(30), period=2.0), model="pf", strokes=3)
    assert d["metrics"]["forward_displacement_m"] == pytest.approx(want.metrics["forward_displacement_m"], rel=1e-12)
    assert d["metric_units"]["mean_speed_m_s"] == "m/s" and d["solver"]["nfev"] > 0


def test_set_routes_robot_and_gait_parameters(cli):
    d = cli.json(
        "swimmer",
        "simulate",
        "--gait",
        "rowing",
        "--strokes",
        "2",
        "--set",
        "drag_transverse=100",
        "--set",
        "gait.duty=0.3",
        "--set",
        "robot.coefficient_basis=per_link",
        "--robot",
        "trident",
    )
    assert d["params"]["drag_transverse"] == 100 and d["params"]["coefficient_basis"] == "per_link"
    assert d["gait"]["duty"] == 0.3
    p = TRIDENT.replace(drag_transverse=100.0, coefficient_basis="per_link")
    want = simulate(p, GAITS["rowing"].replace(duty=0.3), strokes=2)
    assert d["metrics"]["lateral_displacement_m"] == pytest.approx(want.metrics["lateral_displacement_m"], rel=1e-12)


def test_plot_and_animation_files(cli, tmp_path):
    png, gif = tmp_path / "run.png", tmp_path / "run.gif"
    d = cli.json("swimmer", "simulate", "--gait", "z-turn", "--strokes", "2", "--plot", str(png), "--animate", str(gif))
    assert d["plot"] == str(png) and png.stat().st_size > 10_000
    assert gif.read_bytes()[:3] == b"GIF"


def test_human_table_and_listing(cli):
    code, out, _ = cli("swimmer", "simulate", "--gait", "rowing", "--strokes", "2")
    assert code == 0 and "lateral_displacement_cm" in out and "heading_change_deg" in out
    d = cli.json("swimmer", "gaits")
    names = [g["name"] for g in d["gaits"]]
    assert {"sinusoid", "rowing", "biased-sinusoid", "limping-turn", "z-turn"} <= set(names)
    d = cli.json("swimmer", "params", "--robot", "trident-per-link")
    rows = {r["name"]: r for r in d["params"]}
    assert rows["coefficient_basis"]["value"] == "per_link" and rows["drag_transverse"]["unit"] == "kg/m"


@pytest.mark.parametrize(
    "args, match",
    [
        (["--set", "foo=1"], "no parameter 'foo'"),
        (["--set", "link_mass=-1"], "link_mass"),
        (["--set", "theta_max_deg=120"], "theta_max = 2.0944 rad is outside the valid range"),
        (["--set", "period_deg=3"], "not an angle"),
        (["--gait", "crawl"], "unknown gait preset 'crawl'"),
        (["--model", "cfd"], "model = 'cfd'"),
        (["--robot", "aqua"], "unknown robot preset 'aqua'"),
        (["--strokes", "0"], "strokes"),
    ],
)
def test_user_errors_exit_2_with_one_line(cli, args, match):
    code, out, err = cli("swimmer", "simulate", *args)
    assert code == 2 and match in err and "Traceback" not in err


def test_json_records_the_run_and_the_reference_backend(cli):
    d = cli.json(
        "swimmer", "simulate", "--model", "pf", "--gait", "sinusoid", "--duration", "1.5", "--backend", "reference"
    )
    assert d["model_id"] == "swimmer.pf" and d["backend"] == "reference" and d["reason"] == "success"
    assert d["solver"]["name"] == "scipy:RK45" and d["duration_s"] == 1.5 and d["strokes"] == pytest.approx(1.5)
    want = simulate(TRIDENT, "sinusoid", model="pf", duration=1.5, backend="reference")
    assert d["metrics"]["forward_displacement_m"] == pytest.approx(want.metrics["forward_displacement_m"], rel=1e-12)


def test_old_group_name_still_works(cli):
    code, out, err = cli("swim", "simulate", "--gait", "rowing", "--strokes", "1", "--json")
    assert code == 0 and '"status": "success"' in out
