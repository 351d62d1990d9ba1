"""The seams of the swimmer package: the numpy reference stays independent of the fast path, and the
package has no import cycles."""

from __future__ import annotations

import grimp
import pytest


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("aquarom", exclude_type_checking_imports=True)


def test_reference_imports_only_parameters_gaits_and_reasons(graph):
    got = graph.find_modules_directly_imported_by("aquarom.swimmer.reference")
    assert got <= {"aquarom.swimmer.params", "aquarom.swimmer.gaits", "aquarom.results"}, got
    for fast in (
        "aquarom.swimmer.kernels.driver",
        "aquarom.swimmer.simulate",
        "aquarom.swimmer.kinematics",
        "aquarom.swimmer.results",
        "aquarom.integrate.dopri5",
    ):
        assert not graph.chain_exists("aquarom.swimmer.reference", fast), fast
        assert not graph.chain_exists("aquarom.swimmer.hybrid", fast), fast
        assert not graph.chain_exists("aquarom.swimmer.lighthill", fast), fast


def test_only_the_reference_dispatch_reaches_the_reference(graph):
    importers = graph.find_modules_that_directly_import("aquarom.swimmer.reference")
    # simulate(backend="reference"); the reproduction's energy figures; results only in the deprecated
    # SwimResult.joint_reactions() (removed in 0.3.0)
    # the hybrid model (numpy only) is built on the reference's kinematics, joints and drag
    assert importers <= {
        "aquarom.swimmer.simulate",
        "aquarom.swimmer.reproduce",
        "aquarom.swimmer.results",
        "aquarom.swimmer.hybrid",
        "aquarom.swimmer.lighthill",
        # the tabulated hybrid's fields reuse the reference's centre-of-pressure offsets, heading map and
        # torque sampling; the MuJoCo model computes its metrics with the reference's metric function
        "aquarom.swimmer.hybrid_table",
        "aquarom.swimmer.mujoco_model",
    }, importers
    for m in (
        "aquarom.swimmer.kinematics",
        "aquarom.swimmer.metrics",
        "aquarom.swimmer.gaits",
        "aquarom.swimmer.params",
    ) + tuple(sorted(graph.find_descendants("aquarom.swimmer.kernels"))):
        assert not graph.chain_exists(m, "aquarom.swimmer.reference"), m


def test_no_import_cycles_in_the_swimmer_package(graph):
    mods = sorted(m for m in graph.modules if m.startswith("aquarom.swimmer") and ".workbench" not in m)
    cycles = [
        (a, b)
        for i, a in enumerate(mods)
        for b in mods[i + 1 :]
        if graph.chain_exists(a, b) and graph.chain_exists(b, a)
    ]
    assert not cycles, cycles


def test_importing_the_package_compiles_nothing():
    import subprocess
    import sys

    code = "import sys, aquarom.swimmer, aquarom.swimmer.catalog; print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
