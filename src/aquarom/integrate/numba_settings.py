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

Importing this module imports numba.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba as nb

__all__ = ["JIT_OPTIONS", "ALLOWED_FASTMATH", "kernel"]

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
    if func is None:
        return lambda f: nb.njit(**opts)(f)
    return nb.njit(**opts)(func)
