"""CMA-ES (via the ``cma`` package) as an ask/tell optimiser in the unit box.

Global search for rugged objectives: a population of ``popsize`` points per
generation is asked at once (so a batch evaluator evaluates them together).
Bounds are handled by ``cma``'s boundary transformation onto ``[0, 1]^d``
(every asked point lies in the box). Failed evaluations (``inf``/NaN) are
replaced, for the update only, by the worst finite value of the generation plus
its spread (CMA-ES ranks points, so this marks them as worst without a
numerical overflow); the history keeps them as failed.

``cma`` is imported when a :class:`CMAES` is built. It seeds numpy's global
random state from ``seed``; runs are reproducible for a given seed and order of
evaluations.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError

__all__ = ["CMAES"]


class CMAES:
    """Ask/tell CMA-ES in the unit box (minimisation).

    Parameters
    ----------
    x0: start mean in the unit box [-], shape ``(d,)``.
    sigma0: initial step size (fraction of each parameter's range) [-], in (0, 1].
    popsize: points per generation (default ``4 + 3 ln d``).
    seed: random seed (reproducible runs).
    max_evals: most evaluations [-] (``None``: no limit).
    xatol: stop when the search distribution is narrower than this [-] (unit box).
    fatol: stop when the values of recent generations differ by less than this [objective units].
    """

    def __init__(
        self,
        x0: ArrayLike,
        *,
        sigma0: float = 0.25,
        popsize: int | None = None,
        seed: int = 1,
        max_evals: int | None = 1000,
        xatol: float = 1e-4,
        fatol: float = 1e-8,
    ) -> None:
        try:
            import cma
        except ImportError as exc:  # pragma: no cover - optional dependency
            raise ParameterError("CMA-ES needs the 'cma' package: pip install 'aquarom[sweeps]'") from exc
        x0 = np.asarray(x0, float).reshape(-1)
        if np.any(x0 < 0) or np.any(x0 > 1):
            raise ParameterError("x0 must lie in the unit box")
        if not 0 < sigma0 <= 1:
            raise ParameterError(f"sigma0 = {sigma0} must be in (0, 1] (a fraction of each parameter's range)")
        if popsize is not None and popsize < 2:
            raise ParameterError(f"popsize = {popsize} must be >= 2")
        self.dim = x0.size
        opts = {
            "bounds": [0.0, 1.0],
            "seed": int(seed) if seed else 1,
            "verbose": -9,
            "tolx": float(xatol),
            "tolfun": float(fatol),
            "tolfunhist": float(fatol),
        }
        if popsize:
            opts["popsize"] = int(popsize)
        if max_evals is not None:
            opts["maxfevals"] = int(max_evals)
        if self.dim == 1:
            # cma refuses 1-D problems; pad with a dummy coordinate that the objective ignores
            x0 = np.concatenate([x0, [0.5]])
        self._pad = self.dim == 1
        self.es = cma.CMAEvolutionStrategy(list(x0), float(sigma0), opts)
        self.max_evals = max_evals
        self.n_evals = 0
        self._asked: list[np.ndarray] | None = None

    @property
    def done(self) -> bool:
        """Whether the search has stopped."""
        return bool(self.es.stop()) or (self.max_evals is not None and self.n_evals >= self.max_evals)

    @property
    def stop_reason(self) -> str:
        """Why the search stopped (``cma``'s stop conditions, or ``max_evals``; empty while running)."""
        s = self.es.stop() or {}
        if not s and self.max_evals is not None and self.n_evals >= self.max_evals:
            return "max_evals"
        if "maxfevals" in s:
            return "max_evals"
        return ",".join(s) if s else ""

    @property
    def converged(self) -> bool:
        """Whether it stopped on a tolerance (not on the evaluation budget)."""
        s = self.es.stop() or {}
        return bool(s) and not ({"maxfevals", "maxiter"} & set(s))

    def ask(self) -> np.ndarray | None:
        """The next generation, shape ``(popsize, d)`` in the unit box (``None`` when done)."""
        if self.done:
            return None
        self._asked = self.es.ask()
        X = np.clip(np.asarray(self._asked, float), 0.0, 1.0)
        return X[:, :1] if self._pad else X

    def tell(self, values: ArrayLike) -> None:
        """Values of the last asked generation (``inf``/NaN marks failures).

        Parameters
        ----------
        values:
            One objective value per asked point, in the objective's units [objective units].
        """
        if self._asked is None:
            raise ParameterError("tell() without a pending ask()")
        f = np.asarray(values, float).reshape(-1)
        if f.size != len(self._asked):
            raise ParameterError(f"told {f.size} values for a generation of {len(self._asked)}")
        ok = np.isfinite(f)
        if not ok.all():
            if ok.any():
                worst, spread = f[ok].max(), np.ptp(f[ok])
                f = np.where(ok, f, worst + max(spread, 1.0))
            else:
                f = np.ones_like(f)
        self.es.tell(self._asked, list(f))
        self.n_evals += f.size
        self._asked = None
