"""The reproduction framework, the CLI's conventions, and import hygiene."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from aquarom import reproduce as rp
from aquarom.reproduce.claims import compare_exact, compare_number, compare_range, inconsistent

P = "paper.txt"


def test_status_is_derived_from_values():
    ok = compare_number(
        "x.a",
        paper=P,
        where="T1",
        claim="c",
        paper_value=200.0,
        our_value=210.0,
        unit="ms",
        rel=0.1,
        why_tolerance="figure resolution",
    )
    assert ok.status == "reproduced"
    bad = compare_number(
        "x.b",
        paper=P,
        where="T1",
        claim="c",
        paper_value=200.0,
        our_value=260.0,
        unit="ms",
        rel=0.1,
        why_tolerance="t",
        if_differs=lambda: "because",
    )
    assert bad.status == "differs" and bad.explanation == "because"
    nan = compare_number(
        "x.c",
        paper=P,
        where="T1",
        claim="c",
        paper_value=1.0,
        our_value=math.nan,
        unit="-",
        abs=10.0,
        why_tolerance="t",
        if_differs="run failed",
    )
    assert nan.status == "differs"
    assert compare_range(
        "x.d",
        paper=P,
        where="s",
        claim="c",
        paper_value="2.2-6.5",
        our_value=3.0,
        unit="-",
        low=2.2,
        high=6.5,
        why_tolerance="t",
    ).reproduced
    assert not compare_exact(
        "x.e", paper=P, where="s", claim="c", paper_value="forward", our_value="backward", if_differs="e"
    ).reproduced
    assert (
        inconsistent(
            "x.f", paper=P, where="s", claim="c", paper_value=1, our_value=2, unit="-", explanation="arithmetic"
        ).status
        == "differs"
    )


def test_differs_without_explanation_is_refused():
    with pytest.raises(ValueError, match="no explanation"):
        compare_number(
            "x.g", paper=P, where="T", claim="c", paper_value=1.0, our_value=2.0, unit="-", rel=0.01, why_tolerance="t"
        )


def _provider_ok(ctx):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    ctx.add_figure(fig, "line", "a line")
    c = compare_number(
        "fake.one",
        paper=P,
        where="T",
        claim="one",
        paper_value=1.0,
        our_value=1.0,
        unit="-",
        abs=0.0,
        why_tolerance="exact",
    )
    return rp.Section("fake", "Fake paper", P, claims=[c])


def _provider_broken(ctx):
    raise RuntimeError("boom")


def test_run_writes_results_and_keeps_finished_sections(tmp_path, monkeypatch):
    monkeypatch.setitem(rp.TARGETS, "fake", (f"{__name__}:_provider_ok", f"{__name__}:_provider_broken"))
    sections, errors = rp.run(["fake"], tmp_path)
    claims = json.loads((tmp_path / "results.json").read_text())
    assert [c["id"] for c in claims] == ["fake.one"]
    keys = {"id", "paper", "where", "claim", "paper_value", "our_value", "unit", "tolerance", "status"}
    assert keys <= set(claims[0])
    assert len(errors) == 1 and "boom" in errors[0][1]
    html = (tmp_path / "report.html").read_text()
    assert "data:image/png;base64," in html and "fake.one" in html and "boom" in html
    assert (tmp_path / "figures" / "line.png").stat().st_size > 0


def test_unknown_target(cli):
    code, out, err = cli("reproduce", "nosuchpaper", "--out", "/tmp/x")
    assert code == 2 and "unknown reproduction target 'nosuchpaper'" in err and "Traceback" not in err


def test_cli_usage_error_exit_code(cli):
    code, _, err = cli("reproduce", "--no-such-option")
    assert (
        code == 2 and err.startswith("error: no such option: --no-such-option") and len(err.strip().splitlines()) == 1
    )


def test_version(cli):
    code, out, _ = cli("version")
    assert code == 0 and out.strip()


def test_core_import_pulls_no_plotting_or_compiler():
    code = (
        "import sys, aquarom, aquarom.params, aquarom.results, aquarom.metrics, aquarom.dataio, aquarom.reproduce;"
        "bad=[m for m in ('matplotlib','numba','mujoco','dask','xarray') if m in sys.modules];"
        "print(','.join(bad))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def _aquarom(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    import os
    from pathlib import Path

    e = dict(os.environ if env is None else env)
    src = str(Path(__file__).resolve().parents[2] / "src")
    e["PYTHONPATH"] = os.pathsep.join([src, e.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    argv = [sys.executable, "-c", "import sys; from aquarom.cli import main; sys.exit(main())", *args]
    return subprocess.run(argv, capture_output=True, text=True, env=e, timeout=1200)


def test_reproduce_help_states_the_merge_and_resume_policy():
    r = _aquarom("reproduce", "--help")
    text = " ".join(r.stdout.split())
    assert r.returncode == 0
    assert "merged into" in text and "--resume" in text and "refused" in text and "docs/reproduction.md" in text


@pytest.mark.slow
def test_warmup_compiles_once_then_is_cached():
    first = _aquarom("warmup", "--json")
    assert first.returncode == 0, first.stderr
    a = json.loads(first.stdout)
    assert a["runs"] >= 5 and not a["errors"] and a["kernels_ready"] > 0
    assert set(a["models"]) >= {"aqua.axis example", "swimmer.sc example", "quadruped.multibody example"}
    second = _aquarom("warmup", "--json")
    assert second.returncode == 0, second.stderr
    b = json.loads(second.stdout)
    assert b["compiled"] == 0  # everything came from numba's cache
    assert "compiling numba kernels" not in second.stderr
    assert "Traceback" not in first.stderr + second.stderr
    human = _aquarom("warmup")
    assert human.returncode == 0 and "0 kernel compilations" in human.stderr and "already cached" in human.stderr
