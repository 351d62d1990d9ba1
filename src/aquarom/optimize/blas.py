"""Results that do not depend on the BLAS thread count: :func:`single_threaded_blas`.

A multi-threaded BLAS/LAPACK call on a tall matrix shares its work among the threads, and
the last bits of its result can depend on how many threads ran it. An optimiser that decides
on small gains then stops elsewhere: the AQUA fits' SciPy trust-region finish
(:func:`scipy.optimize.least_squares`, ``method="trf"``, whose exact step takes an SVD
of the tall ``N x k`` Jacobian, LAPACK ``gesdd``: the same input gave the same singular
values but left singular vectors differing in the last bits) ended the linear+quadratic
pitch fit of the reproduction at SSR 539.3 deg^2 on one thread and 563.6 deg^2 on two. Our
own code forms ``J^T J`` in a compiled single-threaded pass
(:func:`~aquarom.optimize.least_squares.normal_equations`); SciPy's internals cannot be
reordered, so a fit runs them with the BLAS on one thread (for such tall, thin matrices
also the faster choice on a busy machine: that fit's comparison took 43 s on two threads
before, 5.6 s after).

:func:`single_threaded_blas` sets every OpenBLAS that the process has loaded (numpy's and
SciPy's wheels each bring their own, found in ``/proc/self/maps`` on Linux and beside the
packages elsewhere) to one thread for the duration of a ``with`` block and then restores
their thread counts. The setting is process-wide, so the context counts its users: with
fits running in several Python threads (:func:`aquarom.aqua.identify.fit_axes`), the BLAS
stays on one thread until the last one leaves. Other BLAS libraries (MKL, BLIS,
Accelerate) are left alone (:func:`blas_libraries` says what was found); there the result
may still depend on their thread count. This module is generic: it knows nothing about any
model.

Why not ``threadpoolctl``: its 3.8 (the version checked) lets only one "controlling" Python thread change a
pthreads OpenBLAS's limit (the others' calls do nothing), so a fit entered from a worker
thread while another fit's thread holds the control, or a restore made by another thread than
the one that limited, silently leaves the BLAS as it was; the fits here run in worker threads
(:func:`~aquarom.aqua.identify.fit_axes`, the sweeps' threads executor). The two OpenBLAS
calls this module needs are few enough to make directly.
"""

from __future__ import annotations

import ctypes
import functools
import glob
import os
import sys
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import ParamSpec, TypeVar

import numpy  # noqa: F401  (loads numpy's BLAS: one of the libraries controlled here)

__all__ = ["single_threaded_blas", "with_single_threaded_blas", "blas_libraries"]

# (get, set) symbol pairs of OpenBLAS builds: plain, 64-bit interface, and the scipy-openblas wheels' prefixed names
_SYMBOLS = (
    ("openblas_get_num_threads", "openblas_set_num_threads"),
    ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
    ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
)

_LOCK = threading.Lock()
_depth = 0
_saved: list[tuple[Callable[[int], None], int]] = []
_libraries: dict[str, tuple[Callable[[], int], Callable[[int], None]]] | None = None


def _new_lock_in_child() -> None:
    """After a fork: a fresh lock (another thread of the parent may have held this one)."""
    global _LOCK
    _LOCK = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_new_lock_in_child)

P = ParamSpec("P")
R = TypeVar("R")


def _candidate_paths() -> list[str]:
    """Paths of the loaded shared libraries whose name says OpenBLAS."""
    paths: list[str] = []
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as fh:
            for line in fh:
                parts = line.split(None, 5)  # address, perms, offset, device, inode[, path]
                p = parts[5].strip() if len(parts) == 6 else ""
                if "openblas" in os.path.basename(p).lower() and p not in paths:
                    paths.append(p)
    except OSError:  # not Linux: the wheels' bundled libraries beside the packages
        for mod in ("numpy", "scipy"):
            m = sys.modules.get(mod)
            base = os.path.dirname(getattr(m, "__file__", None) or "")
            if not base:
                continue
            for pat in (f"{base}.libs/*openblas*", f"{base}/.dylibs/*openblas*"):
                for p in sorted(glob.glob(pat)):
                    if os.path.abspath(p) not in paths:
                        paths.append(os.path.abspath(p))
    return paths


def _find() -> dict[str, tuple[Callable[[], int], Callable[[int], None]]]:
    """``{path: (get, set)}`` of the OpenBLAS thread controls in this process (looked up once)."""
    global _libraries
    if _libraries is None:
        import scipy.linalg  # noqa: F401  (loads SciPy's)

        found: dict[str, tuple[Callable[[], int], Callable[[int], None]]] = {}
        mode = getattr(os, "RTLD_NOLOAD", 0) | getattr(os, "RTLD_LOCAL", 0)
        for path in _candidate_paths():
            try:
                lib = ctypes.CDLL(path, mode=mode)
            except OSError:
                continue
            for get_name, set_name in _SYMBOLS:
                get_fn, set_fn = getattr(lib, get_name, None), getattr(lib, set_name, None)
                if get_fn is not None and set_fn is not None:
                    get_fn.restype, get_fn.argtypes = ctypes.c_int, []
                    set_fn.restype, set_fn.argtypes = None, [ctypes.c_int]
                    found[path] = (get_fn, set_fn)
                    break
        _libraries = found
    return _libraries


def blas_libraries() -> dict[str, int]:
    """``{path: thread count [-]}`` of the OpenBLAS libraries that :func:`single_threaded_blas` controls
    (empty where the BLAS is another one)."""
    return {p: int(g()) for p, (g, _) in _find().items()}


@contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the block with every loaded OpenBLAS on one thread, so that its results do not depend on the
    machine's core count or ``OPENBLAS_NUM_THREADS``; the thread counts are restored when the last
    (possibly concurrent) user leaves. See the module docstring."""
    global _depth
    with _LOCK:
        if _depth == 0:
            _saved.clear()
            for get_fn, set_fn in _find().values():
                n = int(get_fn())
                if n != 1:
                    _saved.append((set_fn, n))
                    set_fn(1)
        _depth += 1
    try:
        yield
    finally:
        with _LOCK:
            _depth -= 1
            if _depth == 0:
                for set_fn, n in _saved:
                    set_fn(n)
                _saved.clear()


def with_single_threaded_blas(fn: Callable[P, R]) -> Callable[P, R]:
    """Decorator: ``fn`` runs inside :func:`single_threaded_blas` (its signature and docstring kept)."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with single_threaded_blas():
            return fn(*args, **kwargs)

    return wrapper
