"""Residuals and Jacobian of a fit: replaying the logs through the model.

Each log is replayed with its command held between samples (zero-order hold) on the
model's grid starting at the log's first sample (:func:`prepare`, :func:`replay`); the
model angle is interpolated at the log's sample times. :class:`Problem` stacks the angle
errors [deg] of several logs into one residual vector over the free parameters (scaled by
:func:`~aquarom.aqua.identify.problem.typical_scale`) and each log's initial angle and rate,
and differentiates it (finite differences; exact columns for the initial angles).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...errors import DataFormatError, ParameterError
from .. import model as _m
from ..logs import Experiment
from ..params import AxisModel
from .problem import get_value, rate_guess, typical_scale, with_values_fast

#: The parameters of :func:`aquarom.aqua.kernel.run_sensitivities`, in its column order (kept here so that
#: importing this module does not import numba).
SENSITIVITY_PARAMS: tuple[str, ...] = ("c1", "k1", "k2", "t_sat", "m_off", "rate0")

__all__ = ["Prepared", "prepare", "initial_state_for", "replay", "simulate_experiment", "drift_basis", "Problem"]


@dataclass(frozen=True)
class Prepared:
    """A log laid out on the model grid: the held command, and where each log sample falls."""

    exp: Experiment
    cmd: np.ndarray  # command on the model grid
    idx: np.ndarray  # left grid index of each log sample
    w: np.ndarray  # interpolation weight of idx + 1
    y0: float  # filter state y(-1)
    first_cmd: float
    stride: int = 0  # > 0: the log samples are exactly every `stride` grid points (no interpolation)


def prepare(exp: Experiment, model: AxisModel) -> Prepared:
    """Lay ``exp`` out on ``model``'s grid (see :class:`Prepared`)."""
    T = model.filter.period
    t = exp.t - exp.t[0]
    n = int(math.floor(t[-1] / T + 1e-9)) + 2
    if n > 20_000_000:
        raise DataFormatError(f"{exp.name}: {exp.duration:g} s at T = {T:g} s is {n} steps; the limit is 2e7 per log")
    grid = np.arange(n) * T
    k = np.searchsorted(t, grid + 1e-9, side="right") - 1
    cmd = exp.command_pct[np.clip(k, 0, t.size - 1)]
    pos = t / T
    idx = np.minimum(np.floor(pos + 1e-9).astype(np.int64), n - 2)
    w = np.clip(pos - idx, 0.0, 1.0)
    stride = 0
    if idx.size > 1 and np.all(w < 1e-9):
        k = int(idx[1] - idx[0])
        if k > 0 and np.array_equal(idx, np.arange(idx.size) * k):
            stride = k
    return Prepared(
        exp, np.ascontiguousarray(cmd), idx, w, float(exp.command_pct[0]), float(exp.command_pct[0]), stride
    )


def initial_state_for(model: AxisModel, prep: Prepared, angle0: float, rate0: float) -> _m.AxisState:
    """Filter and surface settled under the first command; the body at ``angle0`` [rad], ``rate0`` [rad/s]."""
    ss = _m.steady_state(model, prep.first_cmd)
    return _m.AxisState(prep.y0, ss["surface"], angle0, rate0)


def replay(
    model: AxisModel, prep: Prepared, angle0: float, rate0: float, backend: str, packed: _m.KernelParams | None = None
) -> np.ndarray:
    """Model angle [rad] at the log's sample times, from the initial angle ``angle0`` [rad] and rate ``rate0``
    [rad/s]."""
    init = initial_state_for(model, prep, angle0, rate0)
    if backend == "compiled":
        out, _, n_done = _m.run_compiled(packed if packed is not None else _m.pack(model), prep.cmd, init, record=False)
        phi = out[:, 0]
    else:
        out, _, n_done = _m.run_reference(model, prep.cmd, init)
        phi = out[:, 3]
    if n_done < prep.cmd.size:
        return np.full(prep.idx.size, np.nan)
    if prep.stride:
        return phi[: prep.stride * prep.idx.size : prep.stride]
    return (1.0 - prep.w) * phi[prep.idx] + prep.w * phi[prep.idx + 1]


def simulate_experiment(
    model: AxisModel, exp: Experiment, angle0: float | None = None, rate0: float = 0.0, *, backend: str = "compiled"
) -> np.ndarray:
    """The model's angle [rad] at the log's sample times, for the log's command.

    ``angle0`` [rad] defaults to the first measured angle; ``rate0`` is the initial rate [rad/s].
    """
    prep = prepare(exp, model)
    return replay(model, prep, float(exp.angle[0] if angle0 is None else angle0), float(rate0), backend)


def drift_basis(t: np.ndarray, knot_s: float) -> np.ndarray:
    """The piecewise-linear angle-bias basis of a log with sample times ``t`` [s]: knots every ``knot_s`` [s]
    (rounded so that they split the log evenly; at least one, at the log's end), one hat function per knot
    after the first sample, each 1 at its knot and 0 at the others [-]; shape ``(n, knots)``. The bias is
    0 at the first sample (the initial angle carries the constant part)."""
    tt = np.asarray(t, dtype=float) - float(t[0])
    T = float(tt[-1])
    k = max(1, int(round(T / knot_s))) if T > 0 else 1
    knots = np.linspace(0.0, T if T > 0 else 1.0, k + 1)
    B = np.empty((tt.size, k))
    eye = np.eye(k + 1)
    for i in range(k):
        B[:, i] = np.interp(tt, knots, eye[i + 1])
    return B


class Problem:
    """Stacked residuals [deg] of several experiments and their Jacobian.

    The unknowns are ``x = [free parameters / scale, initial angles [rad], initial rates
    [rad/s] (if fitted), angle-drift coefficients [rad] (with drift_s)]``; :meth:`split` takes the
    first three apart, :meth:`drift_of` the drift. ``x_lo``/``x_hi`` (the scaled bounds of the free
    parameters) keep the finite-difference steps inside the box.

    With ``drift_s`` [s] each log's measured angle is modelled as the model angle plus a slowly varying
    IMU bias, piecewise linear in time with knots every ``drift_s`` seconds (:func:`drift_basis`): the
    coefficients are linear nuisance unknowns with exact Jacobian columns (the dynamics do not depend on
    the angle), so they cost no model evaluation.
    """

    def __init__(
        self,
        model: AxisModel,
        free: list[str],
        exps: list[Experiment],
        backend: str,
        fit_rate0: bool,
        drift_s: float | None = None,
    ) -> None:
        self.base = model
        self.free = free
        self.exps = exps
        self.backend = backend
        self.fit_rate0 = fit_rate0
        self.preps = [prepare(e, model) for e in exps]
        self.meas = [e.angle for e in exps]
        self.ne = len(exps)
        self.ng = len(free)
        self.scale = np.array([typical_scale(n, get_value(model, n), model) for n in free])
        self.rate0_fixed = np.array([rate_guess(e) for e in exps])
        self.offsets = np.cumsum([0] + [e.n for e in exps])
        self.x_lo = np.full(self.ng, -np.inf)
        self.x_hi = np.full(self.ng, np.inf)
        self.nres = int(self.offsets[-1])
        self.nfev = 0
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self.drift_s = drift_s
        self.drift_bases = [drift_basis(e.t, drift_s) for e in exps] if drift_s is not None else []
        self.nd = int(sum(b.shape[1] for b in self.drift_bases))
        self.drift_offsets = np.cumsum([0] + [b.shape[1] for b in self.drift_bases])
        #: The optimiser's Jacobian by forward sensitivities where they apply (:attr:`sensitivities`; off by
        #: default, ``fit(jacobian="sensitivities")`` turns it on).
        self.use_sensitivities = False
        self._model_cache: tuple[bytes, AxisModel, _m.KernelParams | None] | None = None

    @property
    def sensitivities(self) -> bool:
        """Whether :meth:`jacobian`'s forward (optimiser) Jacobian comes from :meth:`sensitivity_jacobian`:
        single shooting with the compiled backend and only parameters of
        :data:`~aquarom.aqua.kernel.SENSITIVITY_PARAMS` free (the model's form is checked per call)."""
        return (
            type(self) is Problem
            and self.backend == "compiled"
            and self.use_sensitivities
            and all(n in SENSITIVITY_PARAMS for n in self.free)
        )

    def _dtheta0(self, model: AxisModel, prep: Prepared) -> np.ndarray:
        """Derivative of the initial surface angle (settled under the first command) by each parameter of
        :data:`~aquarom.aqua.kernel.SENSITIVITY_PARAMS` [rad per SI unit]: it moves with K1 and T_sat where
        the torque limit holds the settled surface (the feedback reading)."""
        out = np.zeros(len(SENSITIVITY_PARAMS))
        f = model.flipper
        theta_e = _m.dead_band(prep.first_cmd / 100.0 * model.surface_angle_max, f.dead_band)
        if f.saturation == "feedback" and f.k1 > 0 and abs(f.k1 * theta_e) > f.t_sat:
            te = math.copysign(f.t_sat, theta_e) / f.k1  # the settled surface: K1 e = +-T_sat (small-angle form)
            out[1] = -te / f.k1
            out[3] = math.copysign(1.0, theta_e) / f.k1
        return out

    def sensitivity_jacobian(self, x: np.ndarray) -> np.ndarray | None:
        """The Jacobian of :meth:`residuals` at ``x`` [as there] by forward sensitivities: one compiled run
        per log with the derivative states integrated alongside
        (:func:`~aquarom.aqua.kernel.run_sensitivities`) instead of one run per free parameter. ``None``
        where it does not apply (a model form other than the small-angle flipper with linear damping, the
        closed-form RK4 body step and one substep, or a run that fails): then finite differences."""
        from .. import kernel as _k

        g, a0, r0 = self.split(x)
        try:
            model, packed = self._model_packed(g)
        except ParameterError:
            return None
        if (
            packed is None
            or packed.form != 0
            or packed.transient != 0
            or packed.c2 != 0.0
            or packed.method != 0
            or packed.substeps != 1
        ):
            return None
        self.nfev += 1
        J = np.zeros((self.nres, x.size))
        deg = 180.0 / math.pi
        cols = np.array([SENSITIVITY_PARAMS.index(n) for n in self.free], dtype=np.int64)
        fac = self.scale * deg
        empty = np.empty((0, len(SENSITIVITY_PARAMS)))
        for j, prep in enumerate(self.preps):
            init = initial_state_for(model, prep, float(a0[j]), float(r0[j]))
            n = prep.cmd.size
            row0 = int(self.offsets[j])
            col_rate = self.ng + self.ne + j if self.fit_rate0 else -1
            out = np.empty(n)
            colmap = np.full(len(SENSITIVITY_PARAMS), -1, dtype=np.int64)
            fac6 = np.zeros(len(SENSITIVITY_PARAMS))
            colmap[cols] = np.arange(self.ng)
            fac6[cols] = fac
            colmap[5], fac6[5] = col_rate, deg
            # regularly sampled logs: the sensitivities at the samples go straight into J's rows
            S = empty if prep.stride else np.empty((n, len(SENSITIVITY_PARAMS)))
            n_done = _k.run_sensitivities(
                prep.cmd,
                packed,
                float(init.filter_pct),
                float(init.surface),
                float(init.angle),
                float(init.rate),
                self._dtheta0(model, prep),
                out,
                S,
                prep.stride,
                colmap,
                fac6,
                J,
                row0,
                prep.idx.size,
            )
            if n_done < n:
                return None
            if not prep.stride and not _k.sample_sensitivities(
                S, prep.idx, prep.w, prep.stride, cols, fac, J, row0, col_rate
            ):
                return None
            J[row0 : int(self.offsets[j + 1]), self.ng + j] = deg
        for j, b in enumerate(self.drift_bases):
            c0 = self.n_state + int(self.drift_offsets[j])
            J[self.offsets[j] : self.offsets[j + 1], c0 : c0 + b.shape[1]] = deg * b
        return J

    @property
    def n_state(self) -> int:
        """The number of unknowns before the drift coefficients [-]."""
        return self.ng + self.ne * (2 if self.fit_rate0 else 1)

    def drift_of(self, x: np.ndarray) -> list[np.ndarray]:
        """The fitted angle bias [rad] at each log's samples (zeros without drift terms), at the unknowns ``x``."""
        if not self.nd:
            return [np.zeros(e.n) for e in self.exps]
        d = x[self.n_state :]
        return [b @ d[self.drift_offsets[j] : self.drift_offsets[j + 1]] for j, b in enumerate(self.drift_bases)]

    def _remember(self, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Keep ``(x, r)`` of the latest evaluation: the optimiser asks for the Jacobian at the point it has
        just evaluated, whose residuals the forward differences then reuse (one evaluation fewer each)."""
        self._last = (x.copy(), r.copy())
        return r

    def recalled(self, x: np.ndarray) -> np.ndarray | None:
        """The residuals [deg] at ``x`` if they are the latest evaluated (a copy), else ``None``."""
        if self._last is not None and np.array_equal(self._last[0], x):
            return self._last[1].copy()
        return None

    def split(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(free parameter values [SI], initial angles [rad], initial rates [rad/s])`` of ``x``."""
        g = x[: self.ng] * self.scale
        a0 = x[self.ng : self.ng + self.ne]
        r0 = x[self.ng + self.ne : self.ng + 2 * self.ne] if self.fit_rate0 else self.rate0_fixed
        return g, a0, r0

    def model_for(self, g: np.ndarray) -> AxisModel:
        """The model with the free parameters at ``g`` [SI]."""
        return with_values_fast(self.base, dict(zip(self.free, g)))

    def predict(self, g: np.ndarray, a0: np.ndarray, r0: np.ndarray) -> list[np.ndarray]:
        """The model angle [rad] at each log's sample times, for the scaled free parameters ``g`` [-] and
        each log's initial angle ``a0`` [rad] and rate ``r0`` [rad/s]."""
        model, packed = self._model_packed(g)
        return [replay(model, p, float(a), float(r), self.backend, packed) for p, a, r in zip(self.preps, a0, r0)]

    def _model_packed(self, g: np.ndarray) -> tuple[AxisModel, _m.KernelParams | None]:
        """The model and its packed form (compiled backend) at ``g`` [SI], the latest one kept: the optimiser
        asks for the Jacobian at the point whose residuals it has just evaluated."""
        key = np.asarray(g, dtype=float).tobytes()
        if self._model_cache is not None and self._model_cache[0] == key:
            return self._model_cache[1], self._model_cache[2]
        model = self.model_for(g)
        packed = _m.pack(model) if self.backend == "compiled" else None
        self._model_cache = (key, model, packed)
        return model, packed

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """Model minus measured angle [deg], all logs stacked (1e6 where the model fails), at the unknowns
        ``x`` [mixed: scaled parameters [-], initial angles [rad], initial rates [rad/s]]."""
        self.nfev += 1
        try:
            pred = self.predict(*self.split(x))
        except ParameterError:
            return np.full(self.nres, 1e6)
        r = np.empty(self.nres)
        drift = self.drift_of(x) if self.nd else None
        for j, p in enumerate(pred):
            sl = slice(self.offsets[j], self.offsets[j + 1])
            np.subtract(p, self.meas[j], out=r[sl])
            if drift is not None:
                r[sl] += drift[j]
        r *= 180.0 / math.pi
        if not np.all(np.isfinite(r)):
            r[~np.isfinite(r)] = 1e6
        return self._remember(x, r)

    def jacobian(self, x: np.ndarray, central: bool = False, steps: np.ndarray | None = None) -> np.ndarray:
        """Jacobian of :meth:`residuals` at the unknowns ``x`` [as in :meth:`residuals`] (forward or ``central``
        differences; exact for the initial angles). ``steps`` [scaled units of x]: the difference step of each
        free model parameter (default ``1e-6 max(|x|, 1)``; a step at the scale of the estimates' spread gives
        the secant slope over it, see :func:`~aquarom.aqua.identify.bootstrap.spread_steps`)."""
        if not central and steps is None and self.sensitivities:
            Js = self.sensitivity_jacobian(x)
            if Js is not None:
                return Js
        nx = x.size
        J = np.zeros((self.nres, nx))
        base = None if central else self.recalled(x)
        if base is None and not central:
            base = self.residuals(x)
        for i in range(self.ng):
            h = 1e-6 * max(abs(x[i]), 1.0) if steps is None else float(steps[i])
            up_ok = x[i] + h <= self.x_hi[i]
            down_ok = x[i] - h >= self.x_lo[i]
            if central and up_ok and down_ok:
                xp, xm = x.copy(), x.copy()
                xp[i] += h
                xm[i] -= h
                J[:, i] = (self.residuals(xp) - self.residuals(xm)) / (2 * h)
            else:  # one-sided, staying inside the bounds
                if base is None:
                    base = self.residuals(x)
                hh = h if up_ok else -h
                xp = x.copy()
                xp[i] += hh
                J[:, i] = (self.residuals(xp) - base) / hh
        # initial angles: exact (the dynamics do not depend on the angle)
        for j in range(self.ne):
            J[self.offsets[j] : self.offsets[j + 1], self.ng + j] = math.degrees(1.0)
        if self.fit_rate0:
            h = 1e-6
            cols = self.ng + self.ne + np.arange(self.ne)
            xp = x.copy()
            xp[cols] += h
            if central:
                xm = x.copy()
                xm[cols] -= h
                d = (self.residuals(xp) - self.residuals(xm)) / (2 * h)
            else:
                d = (self.residuals(xp) - base) / h
            for j in range(self.ne):
                sl = slice(self.offsets[j], self.offsets[j + 1])
                J[sl, cols[j]] = d[sl]
        # drift coefficients: exact (an additive bias)
        for j, b in enumerate(self.drift_bases):
            c0 = self.n_state + int(self.drift_offsets[j])
            J[self.offsets[j] : self.offsets[j + 1], c0 : c0 + b.shape[1]] = math.degrees(1.0) * b
        return J
