"""Optimisation of any model's metric, and hardware-in-the-loop trials.

* :func:`optimize` -- maximise or minimise one metric of a batch evaluator (the
  same callable a sweep uses) over bounded parameters: Nelder–Mead (as in the
  Trident paper) or CMA-ES (global), multi-start, full history, optional
  durable journal with resume; :meth:`OptimizationResult.plot_convergence`.
* :class:`NelderMead`, :class:`CMAES` -- the ask/tell optimisers in the unit box
  ``[0, 1]^d`` (bounds by projection for Nelder–Mead, by ``cma``'s boundary
  transformation for CMA-ES); :class:`Space` maps SI bounds to the box.
* :class:`TrialStore` -- the SQLite store of a hardware-in-the-loop study: one
  trial is asked, run in the pool, and told; the Nelder–Mead state is rebuilt by
  replaying the told history, so it can never disagree with it.

* :func:`single_threaded_blas` (:mod:`.blas`) -- run a block with the BLAS on one thread, so that
  least-squares fits give the same bits on any core count.

* :mod:`.evaluator` -- the batch-evaluator protocol shared with :mod:`aquarom.sweeps`:
  ``evaluate(points) -> BatchResult`` (the older ``(metrics, status, message)`` is
  accepted), :func:`as_batch_result`.

Nothing here knows about a particular robot (this package imports no family, no
sweep and no workbench): give it a batch evaluator.
"""

from __future__ import annotations

from .blas import blas_libraries, single_threaded_blas, with_single_threaded_blas
from .cmaes import CMAES
from .driver import METHODS, OptimizationResult, optimize, plot_convergence
from .evaluator import BatchEvaluator, as_batch_result, reasons_from_status
from .least_squares import LeastSquaresResult, levenberg_marquardt
from .nelder_mead import NelderMead, initial_simplex
from .space import Space
from .trials import Ask, Tell, TrialStore

__all__ = [
    "optimize",
    "OptimizationResult",
    "METHODS",
    "plot_convergence",
    "NelderMead",
    "initial_simplex",
    "CMAES",
    "Space",
    "TrialStore",
    "Ask",
    "Tell",
    "BatchEvaluator",
    "as_batch_result",
    "reasons_from_status",
    "LeastSquaresResult",
    "levenberg_marquardt",
    "single_threaded_blas",
    "with_single_threaded_blas",
    "blas_libraries",
]
