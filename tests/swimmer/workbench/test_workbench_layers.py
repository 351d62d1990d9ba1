"""Layers of the generic machinery and its glue: optimize < families < sweeps < swimmer.workbench < cli.

* optimize knows no robot: it imports nothing from a family, from sweeps or from the workbench;
* sweeps imports no family (and not the workbench);
* the workbench's CLI module is imported by the CLI layer only;
* in these packages an import inside a function is only ever of a heavy optional module
  (never of aquarom, which would hide a cycle).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import aquarom

grimp = pytest.importorskip("grimp")

SRC = Path(aquarom.__file__).resolve().parent
FAMILIES = ("aquarom.aqua", "aquarom.swimmer", "aquarom.quadruped")
#: what may be imported inside a function in these packages (heavy or optional)
HEAVY = {"matplotlib", "xarray", "dask", "distributed", "zarr", "cma", "pandas", "scipy", "numba", "mujoco"}
#: aquarom modules whose import is numba's (compiled kernels): deferred for the same reason
NUMBA_MODULES = {"numba_settings", "dopri5", "fixed_step"}
PACKAGES = ("optimize", "sweeps", "swimmer/workbench")


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("aquarom")


def imported_by(graph, package: str) -> set[str]:
    mods = graph.find_descendants(package) | {package}
    return {
        i
        for m in mods
        for i in graph.find_modules_directly_imported_by(m)
        if not (i == package or i.startswith(package + "."))
    }


def under(modules: set[str], prefixes: tuple[str, ...]) -> set[str]:
    return {m for m in modules if any(m == p or m.startswith(p + ".") for p in prefixes)}


def test_optimize_knows_no_robot_and_no_sweep(graph):
    got = imported_by(graph, "aquarom.optimize")
    assert under(got, (*FAMILIES, "aquarom.sweeps", "aquarom.reproduce", "aquarom.cli")) == set()
    for upper in (*FAMILIES, "aquarom.sweeps"):
        assert graph.find_shortest_chain("aquarom.optimize", upper, as_packages=True) is None, upper


def test_sweeps_import_no_family(graph):
    got = imported_by(graph, "aquarom.sweeps")
    assert under(got, (*FAMILIES, "aquarom.reproduce", "aquarom.cli")) == set()
    for fam in FAMILIES:
        assert graph.find_shortest_chain("aquarom.sweeps", fam, as_packages=True) is None, fam


def test_the_workbench_is_the_glue_above_sweeps(graph):
    got = imported_by(graph, "aquarom.swimmer.workbench")
    for below in ("aquarom.sweeps", "aquarom.optimize", "aquarom.swimmer"):
        assert under(got, (below,)), below
    assert under(got, ("aquarom.aqua", "aquarom.quadruped", "aquarom.reproduce", "aquarom.cli")) == set()
    # nothing of the swimmer itself depends on its workbench
    for m in graph.find_descendants("aquarom.swimmer") - graph.find_descendants("aquarom.swimmer.workbench"):
        if m != "aquarom.swimmer.workbench":
            assert graph.find_shortest_chain(m, "aquarom.swimmer.workbench", as_packages=True) is None, m


def test_the_workbench_cli_is_imported_by_the_cli_layer_only(graph):
    importers = graph.find_modules_that_directly_import("aquarom.swimmer.workbench.cli")
    assert importers and all(m == "aquarom.cli" or m.startswith("aquarom.cli.") for m in importers), importers
    code = (
        "import sys, aquarom.swimmer.workbench, aquarom.swimmer.workbench.reproduce, aquarom.sweeps, aquarom.optimize; "
        "bad = [m for m in sys.modules if m.startswith(('aquarom.cli', 'typer')) or m.endswith('workbench.cli')]; "
        "print(bad); sys.exit(1 if bad else 0)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr


@pytest.mark.parametrize("package", PACKAGES)
def test_function_level_imports_are_only_heavy_optional_modules(package):
    bad = []
    for f in sorted((SRC / package).rglob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for sub in ast.walk(node):
                if isinstance(sub, ast.Import):
                    names = [a.name for a in sub.names]
                elif isinstance(sub, ast.ImportFrom):
                    names = ["." * sub.level + (sub.module or "")]
                else:
                    continue
                bad += [
                    f"{f.relative_to(SRC)}:{sub.lineno}: {n}"
                    for n in names
                    if n.split(".")[0] not in HEAVY and n.split(".")[-1] not in NUMBA_MODULES
                ]
    assert bad == []
