"""The tests tree mirrors the source tree (CONTRIBUTING.md, "Layout").

* every package under ``src/aquarom`` has its tests in the same path under ``tests/``
  (``aquarom/quadruped/multibody`` -> ``tests/quadruped/multibody``); the modules directly in
  ``aquarom/`` (the core) are tested in ``tests/core``;
* every directory holding test modules is such a mirror (no stale homes left behind after a move);
* test-module basenames are unique across the whole tree, so pytest's default import mode never
  confuses two of them and a name says where a test lives.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src" / "aquarom"
TESTS = ROOT / "tests"
#: where the tests of the modules directly in src/aquarom (errors, params, results, ...) live
CORE_TESTS = TESTS / "core"


def _packages() -> list[Path]:
    """Every package below src/aquarom (not aquarom itself), as a path relative to it."""
    return sorted(p.parent.relative_to(SRC) for p in SRC.rglob("__init__.py") if p.parent != SRC)


def _test_modules() -> list[Path]:
    return sorted(p for p in TESTS.rglob("*.py") if p.name.startswith("test_") or p.name.endswith("_test.py"))


def test_every_package_has_a_test_directory() -> None:
    missing = [
        f"src/aquarom/{rel.as_posix()} -> tests/{rel.as_posix()}/" for rel in _packages() if not (TESTS / rel).is_dir()
    ]
    if missing:
        pytest.fail(
            f"{len(missing)} package(s) without their mirrored tests directory:\n  " + "\n  ".join(missing),
            pytrace=False,
        )


def test_every_test_directory_mirrors_a_package() -> None:
    allowed = {TESTS, CORE_TESTS} | {TESTS / rel for rel in _packages()}
    stray = sorted({p.parent for p in _test_modules()} - allowed)
    lines = [
        f"tests/{d.relative_to(TESTS).as_posix()}/ ({', '.join(sorted(p.name for p in d.glob('test_*.py')))})"
        for d in stray
    ]
    if lines:
        pytest.fail(
            f"{len(lines)} test director(y/ies) that mirror no package of src/aquarom "
            "(move the tests to tests/<package path>/, with git mv):\n  " + "\n  ".join(lines),
            pytrace=False,
        )


def test_test_module_basenames_are_unique() -> None:
    by_name: dict[str, list[str]] = defaultdict(list)
    for p in _test_modules():
        by_name[p.name].append(p.relative_to(ROOT).as_posix())
    clashes = {name: paths for name, paths in sorted(by_name.items()) if len(paths) > 1}
    if clashes:
        pytest.fail(
            f"{len(clashes)} test-module basename(s) used more than once:\n  "
            + "\n  ".join(f"{name}: {', '.join(paths)}" for name, paths in clashes.items()),
            pytrace=False,
        )


def test_the_layout_is_read_from_disk() -> None:
    # guards the three tests above against passing vacuously (a wrong ROOT finds nothing)
    assert {"aqua", "swimmer", "quadruped"} <= {p.as_posix() for p in _packages()}
    assert len(_test_modules()) > 10
