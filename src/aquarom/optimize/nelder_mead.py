"""Bounded Nelder–Mead as an ask/tell state machine.

The algorithm is the classic Nelder–Mead simplex method (reflection ``rho = 1``,
expansion ``chi = 2``, contraction ``psi = 1/2``, shrink ``sigma = 1/2``; the
variant of Lagarias et al. 1998 also used by :func:`scipy.optimize.minimize`),
minimising ``f`` in the unit box ``[0, 1]^d`` (see :class:`~aquarom.optimize.space.Space`).

**Bounds: projection.** Every trial point (initial vertex, reflection,
expansion, contraction, shrunk vertex) is projected onto the box by clipping
each coordinate to ``[0, 1]`` before it is evaluated. A simplex can therefore
collapse onto a face of the box when the optimum lies on a bound; that is the
intended behaviour (the search continues in the face).

**Ask/tell.** :meth:`NelderMead.ask` returns the next point to evaluate (in the
unit box), :meth:`NelderMead.tell` gives its value. Each iteration needs one to
three evaluations (reflect, then maybe expand or contract), and a *shrink* needs
``d`` more, asked one by one; the state machine handles all of them in order, so
an experimenter running one trial at a time (hardware in the loop) just asks
again. The sequence of asked points is a deterministic function of the told
values, so the whole state can be rebuilt by *replaying* a stored history
(:meth:`NelderMead.replay`); this is what the SQLite trial store does.

Failed evaluations are told as ``inf`` (worst possible): the simplex moves away.

Stopping: when every vertex is within ``xatol`` of the best (max norm, unit box)
and every value within ``fatol`` of the best value (scipy's criterion), or after
``max_evals`` evaluations.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import ParameterError, StoreError

__all__ = ["NelderMead", "initial_simplex"]


def initial_simplex(x0: np.ndarray, step: float | Sequence[float] = 0.1) -> np.ndarray:
    """``x0`` plus one vertex per axis at ``x0 + step e_k`` (unit box), stepping
    backwards where a forward step would leave the box. Shape ``(d + 1, d)``.

    Parameters
    ----------
    x0:
        The first vertex, in the unit box [-], shape ``(d,)``.
    step:
        Edge length as a fraction of each parameter's range [-], a scalar or one per axis.
    """
    x0 = np.asarray(x0, float).reshape(-1)
    d = x0.size
    steps = np.broadcast_to(np.asarray(step, float), (d,))
    if np.any(steps <= 0) or np.any(steps > 1):
        raise ParameterError(f"initial step = {step} must be in (0, 1] (a fraction of each parameter's range)")
    if np.any(x0 < 0) or np.any(x0 > 1):
        raise ParameterError("x0 must lie in the unit box")
    sim = np.tile(x0, (d + 1, 1))
    for k in range(d):
        sim[k + 1, k] = x0[k] + steps[k] if x0[k] + steps[k] <= 1 else x0[k] - steps[k]
    return sim


@dataclass
class _Eval:
    x: np.ndarray
    kind: str


class NelderMead:
    """Ask/tell Nelder–Mead in the unit box (minimisation).

    Parameters
    ----------
    x0:
        Start point in the unit box [-], shape ``(d,)`` (ignored if ``simplex`` is given).
    step:
        Initial simplex edge as a fraction of each parameter's range [-] (scalar or per axis).
    simplex:
        An explicit initial simplex ``(d + 1, d)`` (unit box).
    xatol:
        Convergence tolerance on the simplex size [-] (unit box).
    fatol:
        Convergence tolerance on the spread of the values [objective units].
    max_evals:
        Most evaluations [-] (``None``: unlimited).
    adaptive:
        Dimension-dependent coefficients (Gao & Han 2012) instead of the classic ones.
    """

    def __init__(
        self,
        x0: ArrayLike | None = None,
        *,
        step: float | Sequence[float] = 0.1,
        simplex: ArrayLike | None = None,
        xatol: float = 1e-4,
        fatol: float = 1e-4,
        max_evals: int | None = None,
        adaptive: bool = False,
    ) -> None:
        if simplex is None:
            if x0 is None:
                raise ParameterError("give x0 or an initial simplex")
            sim = initial_simplex(np.asarray(x0, float), step)
        else:
            sim = np.array(simplex, float)
            if sim.ndim != 2 or sim.shape[0] != sim.shape[1] + 1:
                raise ParameterError(f"an initial simplex has shape (d + 1, d), got {sim.shape}")
        self.dim = sim.shape[1]
        d = self.dim
        if adaptive:
            self.rho, self.chi, self.psi, self.sigma = 1.0, 1 + 2 / d, 0.75 - 1 / (2 * d), 1 - 1 / d
        else:
            self.rho, self.chi, self.psi, self.sigma = 1.0, 2.0, 0.5, 0.5
        if xatol < 0 or fatol < 0:
            raise ParameterError(f"tolerances must be >= 0, got xatol={xatol}, fatol={fatol}")
        self.xatol, self.fatol = float(xatol), float(fatol)
        if max_evals is not None and max_evals < 1:
            raise ParameterError(f"max_evals = {max_evals} must be >= 1")
        self.max_evals = max_evals
        self.sim = np.clip(sim, 0.0, 1.0)
        self.fsim = np.full(d + 1, np.inf)
        self.n_evals = 0
        self.iterations = 0
        self.history: list[tuple[np.ndarray, float, str]] = []
        self.converged = False
        self._pending: _Eval | None = None
        self._gen = self._run()
        self._advance(None)

    # -- the algorithm, as a generator yielding points and receiving values ------------
    def _run(self):
        clip = lambda v: np.clip(v, 0.0, 1.0)  # noqa: E731 - projection onto the box
        n = self.dim
        sim = self.sim.copy()
        fsim = np.full(n + 1, np.inf)
        for k in range(n + 1):
            fsim[k] = yield _Eval(sim[k].copy(), "initial")
            self.fsim = fsim.copy()
        order = np.argsort(fsim)
        sim, fsim = sim[order], fsim[order]
        self.sim, self.fsim = sim.copy(), fsim.copy()
        rho, chi, psi, sigma = self.rho, self.chi, self.psi, self.sigma
        while True:
            spread_x = float(np.max(np.abs(sim[1:] - sim[0])))
            with np.errstate(invalid="ignore"):
                spread_f = float(np.max(np.abs(fsim[0] - fsim[1:])))
            if spread_x <= self.xatol and spread_f <= self.fatol:
                self.converged = True
                return
            xbar = np.add.reduce(sim[:-1], 0) / n
            xr = clip((1 + rho) * xbar - rho * sim[-1])
            fxr = yield _Eval(xr, "reflect")
            doshrink = False
            if fxr < fsim[0]:
                xe = clip((1 + rho * chi) * xbar - rho * chi * sim[-1])
                fxe = yield _Eval(xe, "expand")
                if fxe < fxr:
                    sim[-1], fsim[-1] = xe, fxe
                else:
                    sim[-1], fsim[-1] = xr, fxr
            elif fxr < fsim[-2]:
                sim[-1], fsim[-1] = xr, fxr
            elif fxr < fsim[-1]:
                xc = clip((1 + psi * rho) * xbar - psi * rho * sim[-1])
                fxc = yield _Eval(xc, "contract_outside")
                if fxc <= fxr:
                    sim[-1], fsim[-1] = xc, fxc
                else:
                    doshrink = True
            else:
                xcc = clip((1 - psi) * xbar + psi * sim[-1])
                fxcc = yield _Eval(xcc, "contract_inside")
                if fxcc < fsim[-1]:
                    sim[-1], fsim[-1] = xcc, fxcc
                else:
                    doshrink = True
            if doshrink:
                for j in range(1, n + 1):
                    sim[j] = clip(sim[0] + sigma * (sim[j] - sim[0]))
                    fsim[j] = yield _Eval(sim[j].copy(), "shrink")
            self.iterations += 1
            order = np.argsort(fsim)
            sim, fsim = sim[order], fsim[order]
            self.sim, self.fsim = sim.copy(), fsim.copy()

    def _advance(self, value):
        try:
            self._pending = self._gen.send(value) if value is not None else next(self._gen)
        except StopIteration:
            self._pending = None

    # -- public ask/tell ----------------------------------------------------------------
    @property
    def done(self) -> bool:
        """True when converged or out of evaluations."""
        return self._pending is None or (self.max_evals is not None and self.n_evals >= self.max_evals)

    @property
    def stop_reason(self) -> str:
        """Why the search stopped: ``"converged"``, ``"max_evals"``, or ``""`` while it goes on."""
        if self.converged:
            return "converged"
        if self.max_evals is not None and self.n_evals >= self.max_evals:
            return "max_evals"
        return ""

    def _asked(self) -> _Eval:
        if self.done or self._pending is None:
            raise ParameterError("the optimisation is finished; nothing was asked")
        return self._pending

    def ask(self) -> np.ndarray | None:
        """The next point to evaluate (unit box, shape ``(d,)``), or ``None`` when done."""
        if self.done:
            return None
        return self._asked().x.copy()

    @property
    def next_kind(self) -> str | None:
        """What the next point is: initial, reflect, expand, contract_outside, contract_inside, shrink."""
        return None if self.done else self._asked().kind

    def tell(self, value: float, x: np.ndarray | Sequence[float] | None = None) -> None:
        """Give the value at the last asked point (``inf`` or NaN for a failed evaluation).

        Parameters
        ----------
        value:
            The objective value [objective units].
        x:
            The point it was evaluated at, in the unit box [-] (checked against the asked one).
        """
        pending = self._asked()
        if x is not None and not np.allclose(np.asarray(x, float), pending.x, rtol=0, atol=1e-12):
            raise ParameterError("told a value for a point that was not the one asked")
        v = float(value)
        if not np.isfinite(v):
            v = np.inf
        self.history.append((pending.x.copy(), v, pending.kind))
        self.n_evals += 1
        self._advance(v)

    @classmethod
    def replay(
        cls, history: Iterable[tuple[Sequence[float], float]], *, atol: float = 1e-9, **kwargs: Any
    ) -> NelderMead:
        """Rebuild the state from a told history ``[(x_unit, value), ...]``.

        Raises :class:`StoreError` if a stored point is not the one the algorithm
        asks at that step (a history made with other settings or edited by hand).

        Parameters
        ----------
        history:
            The told points in the unit box [-] and their values [objective units].
        atol:
            Largest difference between a stored and an asked point [-] (unit box).
        kwargs:
            The settings the history was made with (as for :class:`NelderMead`).
        """
        nm = cls(**kwargs)
        for i, (x, v) in enumerate(history):
            want = nm.ask()
            if want is None:
                raise StoreError(f"history entry {i + 1} comes after the optimisation finished ({nm.stop_reason})")
            if not np.allclose(np.asarray(x, float), want, rtol=0, atol=atol):
                raise StoreError(
                    f"history entry {i + 1} is at {np.round(np.asarray(x, float), 6).tolist()} but Nelder-Mead asks "
                    f"{np.round(want, 6).tolist()} there: the history was made with other settings or was edited"
                )
            nm.tell(v)
        return nm

    # -- results ----------------------------------------------------------------------------
    @property
    def best(self) -> tuple[np.ndarray, float]:
        """Best point told so far (unit box) and its value."""
        if not self.history:
            return self.sim[0].copy(), float("inf")
        i = int(np.argmin([h[1] for h in self.history]))
        return self.history[i][0].copy(), self.history[i][1]

    def simplex(self) -> tuple[np.ndarray, np.ndarray]:
        """Current simplex vertices (unit box, best first once the initial simplex is complete) and values."""
        return self.sim.copy(), self.fsim.copy()
