"""Two small reproduction providers for the runner's tests (imported as ``_fake_providers`` by path).

Each claim function sleeps ``FAKE_SLEEP`` seconds (default 0), appends its name to the file
``FAKE_LOG`` (if set) when it starts and ``<name> done`` when it returns, and may add a figure.
``FAKE_FIG_TAG`` is part of one figure's name (so a rerun can rename it: the old one is stale);
``FAKE_FAIL`` names a function that raises; ``FAKE_WARN`` one that warns; ``FAKE_VALUE`` is the value claim ``fake.b`` reports.
"""

from __future__ import annotations

import os
import sys
import time
import warnings
from pathlib import Path

from aquarom import refs
from aquarom.claims import ClaimRegistry, Context, compare_number
from aquarom.errors import PhysicalLimitWarning

FAKE = ClaimRegistry("fake", title="Fake paper A", paper=refs.AQUA)
OTHER = ClaimRegistry("other", title="Fake paper B", paper=refs.TRIDENT)

#: TARGETS of a child process using these providers
TARGETS = {"fake": ("_fake_providers:FAKE",), "other": ("_fake_providers:OTHER",)}


def _log(text: str) -> None:
    path = os.environ.get("FAKE_LOG")
    if path:
        with open(path, "a") as fh:
            fh.write(text + "\n")
            fh.flush()
            os.fsync(fh.fileno())


def _work(name: str) -> None:
    _log(name)
    if os.environ.get("FAKE_FAIL") == name:
        raise RuntimeError(f"{name} failed on purpose")
    if os.environ.get("FAKE_WARN") == name:  # twice: the report notes it once
        for _ in range(2):
            warnings.warn(f"{name} went past a physical limit", PhysicalLimitWarning, stacklevel=2)
        warnings.warn(f"{name} also raised a plain warning", UserWarning, stacklevel=2)
    time.sleep(float(os.environ.get("FAKE_SLEEP", "0")))


def _figure(ctx: Context, name: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 1.5), dpi=50)
    ax.plot([0, 1, 2], [0, 1, 0.5])
    ctx.add_figure(fig, name, f"figure {name}")


def _claim(cid: str, paper: str, value: float = 1.0):
    return compare_number(
        cid,
        paper=paper,
        where="Table 1",
        claim=f"claim {cid}",
        paper_value=1.0,
        our_value=value,
        unit="-",
        rel=0.5,
        why_tolerance="a test",
        if_differs="the value was set to differ",
    )


@FAKE.add("fake.a")
def fake_a(ctx: Context):
    _work("fake_a")
    _figure(ctx, "fake_a")
    _log("fake_a done")
    return _claim("fake.a", FAKE.paper.file)


@FAKE.add("fake.b", "fake.b2")
def fake_b(ctx: Context):
    _work("fake_b")
    value = float(os.environ.get("FAKE_VALUE", "1.0"))
    _log("fake_b done")
    return [_claim("fake.b", FAKE.paper.file, value), _claim("fake.b2", FAKE.paper.file)]


@FAKE.add("fake.c")
def fake_c(ctx: Context):
    _work("fake_c")
    _figure(ctx, f"fake_c_{os.environ.get('FAKE_FIG_TAG', 'v1')}")
    _log("fake_c done")
    return _claim("fake.c", FAKE.paper.file)


@FAKE.material
def fake_material(ctx: Context) -> None:
    _work("fake_material")
    _figure(ctx, "fake_material")
    ctx.add_note("a note of the fake section")
    ctx.add_table("a fake table", ["x", "y"], [[1, 2.5]])
    _log("fake_material done")


@OTHER.add("other.x")
def other_x(ctx: Context):
    _work("other_x")
    _figure(ctx, "other_x")
    _log("other_x done")
    return _claim("other.x", OTHER.paper.file)


@OTHER.add("other.y")
def other_y(ctx: Context):
    _work("other_y")
    _log("other_y done")
    return _claim("other.y", OTHER.paper.file, 3.0)


CHILD = f"""
import sys
sys.path.insert(0, {str(Path(__file__).parent)!r})
import _fake_providers
from aquarom import reproduce as rp
rp.TARGETS.clear()
rp.TARGETS.update(_fake_providers.TARGETS)
from aquarom.cli import main
sys.exit(main(sys.argv[1:]))
"""


def child_argv(*args: str) -> list[str]:
    """``python -c CHILD args``: the aquarom CLI with these providers as its only targets."""
    return [sys.executable, "-c", CHILD, *args]
