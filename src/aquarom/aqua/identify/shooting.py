"""Multiple shooting: each log cut into segments, each segment with its own initial body state.

A long log with IMU drift fitted by single shooting (one initial state per log) makes the
model parameters absorb the drift: the angle error grows along the log and the fit bends
the dynamics to follow it. With ``fit(..., segment_s=S)`` every log is cut into segments
of ``S`` seconds; each segment starts from its own fitted body angle and rate, so a drift
(or a slowly wandering bias) only has to be followed for ``S`` seconds and is absorbed by
the segments' initial angles.

The command filter and the flipper surface do not depend on the body, so their state at a
segment's start is the one of one replay of the whole log (:meth:`SegmentedProblem.predict`
replays the log once, then each segment from its start); a segment is therefore as exact
as the single-shooting replay, only the body state is re-estimated.

Continuity
    The body rate is physical and not touched by angle drift, so continuity of the rate is
    asked for as a penalty: one extra residual per segment boundary,
    ``continuity * (rate at the end of segment k - initial rate of segment k+1)`` [deg]
    with ``continuity`` in seconds (default 1 s: a mismatch of 1 deg/s costs as much as one
    sample 1 deg off; 0 switches the penalty off). The angle is deliberately *not* made
    continuous: the jump of the fitted angle at a boundary is the drift of the segment,
    which the fit reports (``FitResult.shooting["angle_jumps_deg"]``).
"""

from __future__ import annotations

import math

import numpy as np

from ...errors import ParameterError
from .. import model as _m
from ..logs import Experiment
from ..params import AxisModel
from .residuals import Prepared, Problem, initial_state_for, prepare

__all__ = ["SegmentedProblem", "split_segments"]


def split_segments(exps: list[Experiment], segment_s: float) -> list[tuple[int, int, int]]:
    """``(log index, first sample, end sample)`` of each segment of ``segment_s`` [s] (the last one of a log
    takes the rest; a remainder shorter than half a segment joins the previous one)."""
    if not (isinstance(segment_s, (int, float)) and math.isfinite(segment_s) and segment_s > 0):
        raise ParameterError(f"segment_s = {segment_s!r} s is outside the valid range (0, inf)")
    out = []
    for j, e in enumerate(exps):
        t = e.t - e.t[0]
        k = np.floor(t / segment_s + 1e-9).astype(np.int64)
        starts = [0] + list(np.nonzero(np.diff(k))[0] + 1)
        ends = starts[1:] + [e.n]
        if len(starts) > 1 and (t[-1] - t[starts[-1]]) < 0.5 * segment_s:
            starts.pop()
            ends.pop(-2)
        for a, b in zip(starts, ends):
            if b - a < 4:
                raise ParameterError(
                    f"segment_s = {segment_s:g} s leaves a segment of {b - a} samples in {e.name}; it needs at least 4 "
                    "(choose longer segments)"
                )
            out.append((j, int(a), int(b)))
    return out


def _slice(e: Experiment, a: int, b: int, k: int) -> Experiment:
    return Experiment(
        name=f"{e.name}#seg{k}",
        t=e.t[a:b],
        command_pct=e.command_pct[a:b],
        angle=e.angle[a:b],
        rate=None if e.rate is None else e.rate[a:b],
        notes=(),
    )


class SegmentedProblem(Problem):
    """The stacked residuals of multiple shooting (see the module docstring).

    The "experiments" of the base :class:`~aquarom.aqua.identify.residuals.Problem` are the
    segments (so each has its own initial angle and rate among the unknowns); :attr:`logs`
    are the whole logs, :attr:`segments` the ``(log, first, end)`` sample ranges.

    Parameters
    ----------
    model:
        The starting model.
    free:
        The free parameters.
    exps:
        The logs.
    backend:
        ``"compiled"`` or ``"reference"``.
    fit_rate0:
        Fit each segment's initial rate.
    segment_s:
        Segment length [s].
    continuity:
        Weight of the rate-continuity penalty [s] (0: none).
    """

    def __init__(
        self,
        model: AxisModel,
        free: list[str],
        exps: list[Experiment],
        backend: str,
        fit_rate0: bool,
        segment_s: float,
        continuity: float = 1.0,
    ) -> None:
        if not (math.isfinite(continuity) and continuity >= 0):
            raise ParameterError(f"continuity = {continuity!r} s is outside the valid range [0, inf)")
        self.logs = exps
        self.segments = split_segments(exps, segment_s)
        self.segment_s = float(segment_s)
        segs = [_slice(exps[j], a, b, k) for k, (j, a, b) in enumerate(self.segments)]
        super().__init__(model, free, segs, backend, fit_rate0)
        self.log_preps: list[Prepared] = [prepare(e, model) for e in exps]
        # grid layout of each segment inside its log's grid
        self.grid: list[tuple[int, int, np.ndarray, np.ndarray]] = []
        for k, (j, a, b) in enumerate(self.segments):
            lp = self.log_preps[j]
            g0 = int(lp.idx[a])
            last = k + 1 == len(self.segments) or self.segments[k + 1][0] != j
            g1 = lp.cmd.size if last else int(lp.idx[self.segments[k + 1][1]]) + 1
            self.grid.append((g0, g1, lp.idx[a:b] - g0, lp.w[a:b]))
        self.boundaries = [k for k in range(len(self.segments) - 1) if self.segments[k + 1][0] == self.segments[k][0]]
        self.continuity = float(continuity) if fit_rate0 else 0.0
        self.ncont = len(self.boundaries) if self.continuity > 0 else 0
        self.nsamples = self.nres
        self.nres = self.nsamples + self.ncont
        self._end_rates = np.zeros(len(self.segments))

    def _run(self, g: np.ndarray, a0: np.ndarray, r0: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        model = self.model_for(g)
        packed = _m.pack(model) if self.backend == "compiled" else None
        fs = []  # (filter, surface) along each log
        for lp in self.log_preps:
            init = initial_state_for(model, lp, 0.0, 0.0)
            if packed is not None:
                out, _, n_done = _m.run_compiled(packed, lp.cmd, init, record=True)
                fs.append((out[:, 0].copy(), out[:, 1].copy(), n_done))
            else:
                out, _, n_done = _m.run_reference(model, lp.cmd, init)
                fs.append((out[:, 0], out[:, 1], n_done))
        preds = []
        end_rates = np.full(len(self.segments), np.nan)
        for k, (j, a, b) in enumerate(self.segments):
            g0, g1, idx, w = self.grid[k]
            y, th, n_full = fs[j]
            if n_full < g1:
                preds.append(np.full(b - a, np.nan))
                continue
            if g0 == 0:
                init = initial_state_for(model, self.log_preps[j], float(a0[k]), float(r0[k]))
            else:
                init = _m.AxisState(float(y[g0 - 1]), float(th[g0 - 1]), float(a0[k]), float(r0[k]))
            cmd = self.log_preps[j].cmd[g0:g1]
            if packed is not None:
                out, _, n_done = _m.run_compiled(packed, cmd, init, record=True)
                phi, rate = out[:, 3], out[:, 4]
            else:
                out, _, n_done = _m.run_reference(model, cmd, init)
                phi, rate = out[:, 3], out[:, 4]
            if n_done < cmd.size:
                preds.append(np.full(b - a, np.nan))
                continue
            top = np.minimum(idx + 1, phi.size - 1)
            preds.append((1.0 - w) * phi[idx] + w * phi[top])
            end_rates[k] = rate[-1]
        return preds, end_rates

    def predict(self, g: np.ndarray, a0: np.ndarray, r0: np.ndarray) -> list[np.ndarray]:
        """The model angle [rad] of each segment, for the free parameters ``g`` [SI] and each segment's
        initial angle ``a0`` [rad] and rate ``r0`` [rad/s]."""
        preds, self._end_rates = self._run(g, a0, r0)
        return preds

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Model minus measured angle [deg] of every segment, then the rate-continuity rows [deg], at the
        unknowns ``x`` [as in :meth:`Problem.residuals`]."""
        self.nfev += 1
        g, a0, r0 = self.split(x)
        try:
            pred, end_rates = self._run(g, a0, r0)
        except ParameterError:
            return np.full(self.nres, 1e6)
        r = np.empty(self.nres)
        for j, p in enumerate(pred):
            sl = slice(self.offsets[j], self.offsets[j + 1])
            np.subtract(p, self.meas[j], out=r[sl])
        r[: self.nsamples] *= 180.0 / math.pi
        if self.ncont:
            kb = np.array(self.boundaries)
            r[self.nsamples :] = self.continuity * np.degrees(end_rates[kb] - r0[kb + 1])
        if not np.all(np.isfinite(r)):
            r[~np.isfinite(r)] = 1e6
        return self._remember(x, r)

    def jacobian(self, x: np.ndarray, central: bool = False, steps: np.ndarray | None = None) -> np.ndarray:
        """Jacobian of :meth:`residuals` at the unknowns ``x`` [as in :meth:`residuals`]; the continuity rows'
        rate columns from perturbing the even and the odd segments apart (``steps`` [scaled units of x]: as in
        :meth:`Problem.jacobian`)."""
        J = super().jacobian(x, central, steps)
        if not (self.ncont and self.fit_rate0):
            return J
        h = 1e-6
        base = None if central else self.residuals(x)
        kb = np.array(self.boundaries)
        rows = self.nsamples + np.arange(self.ncont)
        for parity in (0, 1):
            cols = self.ng + self.ne + np.arange(parity, self.ne, 2)
            xp = x.copy()
            xp[cols] += h
            if central:
                xm = x.copy()
                xm[cols] -= h
                d = (self.residuals(xp)[rows] - self.residuals(xm)[rows]) / (2 * h)
            else:
                assert base is not None
                d = (self.residuals(xp)[rows] - base[rows]) / h
            for i, k in enumerate(kb):
                seg = k if k % 2 == parity else k + 1
                J[rows[i], self.ng + self.ne + seg] = d[i]
        return J

    def per_log(self, values: list[np.ndarray]) -> list[np.ndarray]:
        """Segment arrays ``values`` [any unit] joined back into one array per log."""
        out: list[list[np.ndarray]] = [[] for _ in self.logs]
        for (j, _, _), v in zip(self.segments, values):
            out[j].append(v)
        return [np.concatenate(v) for v in out]

    def first_segments(self) -> list[int]:
        """The index of each log's first segment."""
        seen: dict[int, int] = {}
        for k, (j, _, _) in enumerate(self.segments):
            seen.setdefault(j, k)
        return [seen[j] for j in range(len(self.logs))]
