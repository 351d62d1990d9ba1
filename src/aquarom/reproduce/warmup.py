"""``aquarom warmup``: compile (and cache) every family's numba kernels ahead of the first real run.

Each family lists its models in ``aquarom.<family>.catalog.MODELS`` (:data:`aquarom.families.FAMILIES`);
running each model's short example and its failing run once compiles the kernels they use (and
one small least-squares step compiles the fits' kernel), and
numba's cache (``cache=True``, :mod:`aquarom.integrate.numba_settings`) keeps them for every later
process. Already warm, the same runs load the kernels from the cache: a few seconds in all.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

__all__ = ["warmup", "warmup_runs", "cache_dir"]


def cache_dir() -> str:
    """Where numba keeps the compiled kernels (``NUMBA_CACHE_DIR``, or ``__pycache__`` beside the sources)."""
    from numba.core import config

    return config.CACHE_DIR or "__pycache__ beside aquarom's sources"


def warmup_runs() -> list[tuple[str, Callable[[], Any]]]:
    """``(name, run)`` for every model of every family: its example, then its failing run (if any);
    then the kernels that no model run compiles (the fits' least squares, the swimmer's geometry)."""
    from ..families import FAMILIES

    runs: list[tuple[str, Callable[[], Any]]] = []
    for fam in FAMILIES.values():
        for mid, spec in fam.models().items():
            runs.append((f"{mid} example", spec.example))
            if spec.failing is not None:
                runs.append((f"{mid} failing run", spec.failing))
    runs.append(("optimize least squares", _least_squares))
    runs.append(("aqua fit sensitivities", _aqua_sensitivities))
    runs.append(("swimmer geometry", _swimmer_geometry))
    runs.append(("swimmer hybrid and lighthill", _swimmer_hybrid))
    return runs


def _swimmer_hybrid() -> Any:
    """The hybrid and Lighthill models on the compiled backend: one short run each, single and batched
    (the driver's ``run_hybrid`` and ``run_batch_hybrid``; the first compile takes a minute or more)."""
    from ..swimmer import TRIDENT, simulate, simulate_batch

    for model in ("hybrid", "lighthill"):
        simulate(TRIDENT, "rowing", model=model, duration=0.05)
    return simulate_batch(TRIDENT, ("rowing",), model="hybrid", duration=0.05, threads=1)


def _swimmer_geometry() -> Any:
    """The PF swimmer's connection and curvature on a small grid (``aquarom swimmer geometry``'s kernels)."""
    import numpy as np

    from ..swimmer.geometry import constraint_curvature

    return constraint_curvature(None, np.zeros((2, 2, 2)))


def _aqua_sensitivities() -> Any:
    """A short AQUA pitch fit with the sensitivity Jacobian (``fit_axes``' default; its kernel
    ``run_sensitivities`` is compiled by no model run)."""
    from ..aqua.identify import fit
    from ..aqua.logs import experiment_from_arrays
    from ..aqua.params import preset
    from ..aqua.synth import synthesize

    m = preset("pitch")
    df = synthesize(m, duration=2.0, level=100.0, kind="doublets", hold=(0.5, 1.0), rate_hz=100.0, seed=0)
    exp = experiment_from_arrays(df.time_s, df.command_pct, df.angle_deg, df.rate_deg_s, name="warmup")
    return fit([exp], m, jacobian="sensitivities", multistart=False)


def _least_squares() -> Any:
    import numpy as np

    from ..optimize.least_squares import normal_equations

    return normal_equations(np.ones((3, 2)), np.ones(3))


def warmup(progress: Callable[[int, int, str], None] | None = None) -> dict[str, Any]:
    """Run every model of every family once (example and failing run), compiling what is not cached.

    ``progress``, if given, is called as ``progress(done, total, name)`` before each run (``done`` of
    ``total`` runs finished [-]) and after the last. Returns ``{"runs", "compiled", "kernels",
    "kernels_ready", "seconds", "cache", "models", "errors"}``: ``compiled`` counts the kernel compilations this call did (0 when everything was cached), ``kernels_ready`` the
    registered kernels that now have machine code, ``errors`` ``(run, message)`` of runs that raised.
    """
    from ..integrate import numba_settings as ns

    t0 = time.perf_counter()
    before = ns.compiled_count()
    runs = warmup_runs()
    errors: list[tuple[str, str]] = []
    models: dict[str, float] = {}
    for i, (name, func) in enumerate(runs):
        if progress is not None:
            progress(i, len(runs), name)
        t = time.perf_counter()
        try:
            func()
        except Exception as exc:  # a model that cannot run is reported, the others still warm up
            errors.append((name, f"{type(exc).__name__}: {exc}"))
        models[name] = round(time.perf_counter() - t, 3)
    if progress is not None:
        progress(len(runs), len(runs), "done")
    ready = sum(1 for k in ns.KERNELS if k.signatures)
    return {
        "runs": len(runs),
        "compiled": ns.compiled_count() - before,
        "kernels": len(ns.KERNELS),
        "kernels_ready": ready,
        "seconds": round(time.perf_counter() - t0, 3),
        "cache": cache_dir(),
        "models": models,
        "errors": errors,
    }
