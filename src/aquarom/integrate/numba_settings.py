"""The one numba policy of aquarom's compiled kernels.

* ``cache=True``: compiled once per machine, reused from ``__pycache__`` (a cold start
  compiles; later processes load in well under a second).
* ``nogil=True``: batch APIs run kernels in threads.
* ``fastmath=False`` by default, deliberately: fastmath's ``nnan``/``ninf`` flags let LLVM
  assume that no value is NaN or infinite, and aquarom detects failed runs (a state that
  became NaN or blew up) by exactly those values; ``reassoc``/``arcp``/``afn`` change results
  in ways no tolerance was set for. The one relaxation a kernel may opt into is
  ``contract=True`` (LLVM's ``contract`` flag alone: fused multiply-add). It keeps NaN, inf and
  signed zeros meaningful, rounds *less* often, and is what the swimmer's hot loops need to be
  as fast as they were with ``fastmath=True`` (about 8 % of their time, measured by
  ``benchmarks/swimmer_speed.py``). A kernel that opts in says so in its decorator.
* ``error_model="numpy"`` keeps division by zero producing inf/NaN (detected and reported)
  instead of raising inside a kernel.

Use :func:`kernel` for every compiled function::

    from aquarom.integrate.numba_settings import kernel

    @kernel
    def rhs(t, y, p, out): ...

    @kernel(contract=True)      # fused multiply-add allowed, nothing else
    def hot_loop(...): ...

Every kernel made by :func:`kernel` is listed in :data:`KERNELS` (``aquarom warmup`` reports
how many it compiled or loaded). The first time in a process that an aquarom kernel is
*compiled* (numba found no cached copy: a cold cache, or changed code) :data:`COMPILE_NOTICE`
is passed to :data:`compile_notice` (by default: one line on stderr); loading from the cache
says nothing. :func:`compiled_count` counts the compilations so far.

Importing this module imports numba.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import numba as nb
from numba.core import event as _event

__all__ = [
    "JIT_OPTIONS",
    "ALLOWED_FASTMATH",
    "kernel",
    "KERNELS",
    "COMPILE_NOTICE",
    "compile_notice",
    "compiled_count",
]

#: The keyword arguments every aquarom kernel is compiled with.
JIT_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


#: The only fastmath flags a kernel may use (``kernel(contract=True)``).
ALLOWED_FASTMATH: frozenset[str] = frozenset({"contract"})


def kernel(func: Callable[..., Any] | None = None, *, contract: bool = False, **overrides: Any) -> Any:
    """``numba.njit`` with :data:`JIT_OPTIONS` (``@kernel`` or ``@kernel(inline="always")``).

    ``fastmath`` cannot be overridden; ``contract=True`` allows fused multiply-add and nothing
    else (see the module docstring).
    """
    if "fastmath" in overrides:
        raise ValueError(
            "aquarom kernels do not use fastmath (it breaks NaN/inf failure detection); "
            "kernel(contract=True) allows fused multiply-add only"
        )
    opts = {**JIT_OPTIONS, **overrides}
    if contract:
        opts["fastmath"] = set(ALLOWED_FASTMATH)

    def make(f: Callable[..., Any]) -> Any:
        dispatcher = nb.njit(**opts)(f)
        KERNELS.append(dispatcher)
        return dispatcher

    if func is None:
        return make
    return make(func)


#: Every dispatcher :func:`kernel` made so far, in creation order (kernels built in a factory appear
#: when it runs).
KERNELS: list[Any] = []

#: What is said, once per process, when the first aquarom kernel is compiled rather than loaded.
COMPILE_NOTICE = (
    "aquarom: compiling numba kernels (first run, about 40 s; cached afterwards; "
    "'aquarom warmup' compiles them all ahead)"
)


def _to_stderr(message: str) -> None:
    """The default :data:`compile_notice`: print message on stderr (flushed)."""
    print(message, file=sys.stderr, flush=True)


#: Called with :data:`COMPILE_NOTICE` on the process's first compilation; ``None`` silences it.
compile_notice: Callable[[str], None] | None = _to_stderr

_compiled = [0]


def compiled_count() -> int:
    """How many aquarom kernel compilations (one per kernel and signature) this process has done."""
    return _compiled[0]


class _CompileListener(_event.Listener):
    """Counts aquarom kernels' compilations (numba fires ``numba:compile`` only on a cache miss)."""

    def on_start(self, event: Any) -> None:
        dispatcher = (event.data or {}).get("dispatcher")
        module = getattr(getattr(dispatcher, "py_func", None), "__module__", "") or ""
        if module.split(".")[0] != "aquarom":
            return
        _compiled[0] += 1
        if _compiled[0] == 1 and compile_notice is not None:
            compile_notice(COMPILE_NOTICE)

    def on_end(self, event: Any) -> None:
        return None


_event.register("numba:compile", _CompileListener())
