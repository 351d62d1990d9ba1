"""Simulate the N-link swimmer: one run (:func:`simulate`) or many (:func:`simulate_batch`).

``backend="compiled"`` (default) runs the numba kernels (:mod:`aquarom.swimmer.kernels`) under
the compiled Dormand-Prince 5(4) (``solver=Dopri5(...)``); ``backend="reference"`` runs the
independent numpy implementation (:mod:`aquarom.swimmer.reference`) under
:func:`scipy.integrate.solve_ivp` (``solver=ScipyIVP(...)``). Both return the same
:class:`~aquarom.swimmer.SwimResult`; a failed run is a result with ``status="failed"``, its
:class:`~aquarom.results.Reason` and a message ending with the remedy.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from ..contract import check_backend, check_horizon, check_memory, deprecated
from ..errors import ParameterError
from ..integrate.options import Dopri5, ScipyIVP, SolverOptions, solver_options
from ..results import BatchResult, Reason
from . import reference
from .gaits import (
    GAITS,
    KIND_BUEHLER,
    KIND_SINUSOID,
    TABLE_WIDTH,
    BuehlerGait,
    Gait,
    JointTrajectory,
    SinusoidGait,
    _derived_columns,
    _signs_and_scales,
    as_gait,
)
from .kernels.layout import INFO, MODEL_CODES, N_INFO, N_METRICS, N_PARAMS, PARAM, n_states, pack_params
from .metrics import BATCH_EXTRA_UNITS, METRIC_UNITS, METRICS
from .params import TRIDENT, SwimmerParams
from .results import MODEL_IDS, SwimResult, state_names, trajectory_outputs

__all__ = ["simulate", "simulate_batch", "DEFAULT_STROKES", "DEFAULT_SAMPLES_PER_STROKE"]

#: the run length when neither ``strokes`` nor ``duration`` is given
DEFAULT_STROKES = 10
#: output samples per stroke by default
DEFAULT_SAMPLES_PER_STROKE = 100

#: the loose solver keywords of aquarom 0.1, folded into the solver options (deprecated)
_LEGACY_SOLVER_KEYWORDS = ("rtol", "atol", "first_step", "max_step", "max_steps", "max_abs")


# ---------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------


def _check_model(model: str) -> str:
    if model not in MODEL_IDS:
        raise ParameterError(
            f"model = {model!r} is not valid: must be 'sc' (slender cylinder), 'pf' (potential flow) "
            "'hybrid' (SC drag and joints with the PF's coupled added mass), 'lighthill' (elongated-body theory) "
            "or 'mujoco' (MuJoCo's ellipsoid fluid model)"
        )
    return model


def _check_hybrid_backend(model: str, backend: str, params: Any = None) -> None:
    """Refuse, before any computation, what the hybrid and Lighthill models cannot run: parameters they
    do not support (:func:`~aquarom.swimmer.hybrid.check_hybrid`), and on the compiled backend the
    direct panel solution (``hybrid_added_mass="panel"``: numpy only)."""
    if model not in _SC_STATE_MODELS:
        return
    if isinstance(params, SwimmerParams):
        from .hybrid import check_hybrid

        check_hybrid(params, model)
        if (
            backend == "compiled"
            and model == "hybrid"
            and params.added_mass_coupling == "coupled"
            and params.hybrid_added_mass == "panel"
        ):
            raise ParameterError(
                "SwimmerParams.hybrid_added_mass = 'panel' (the direct panel solution at every step) runs on "
                "backend='reference' only: give backend='reference' (solver=ScipyIVP(...)), or "
                "hybrid_added_mass='table' (three links) for the compiled kernels"
            )


#: the models with the SC state besides SC: their own vector field, SC's joints, events and metrics
_SC_STATE_MODELS = ("hybrid", "lighthill")


def _check_samples(samples_per_stroke: Any) -> int:
    if isinstance(samples_per_stroke, bool) or not (
        isinstance(samples_per_stroke, (int, np.integer)) and samples_per_stroke >= 2
    ):
        raise ParameterError(f"samples_per_stroke = {samples_per_stroke!r} must be an integer >= 2")
    return int(samples_per_stroke)


def _solver(
    solver: SolverOptions | str | None, backend: str, legacy: dict[str, Any], where: str = "simulate"
) -> tuple[Dopri5 | ScipyIVP, str]:
    """The solver options object and the backend, with the deprecated spellings folded in."""
    backend = check_backend(backend)
    if isinstance(solver, str) and solver.strip().startswith("scipy") and backend == "compiled":
        method = solver.partition(":")[2] or "RK45"
        deprecated(
            f"{where}(solver={solver!r})",
            f"{where}(backend='reference', solver=ScipyIVP(method={method!r}))",
            stacklevel=5,
        )
        backend = "reference"
    if backend == "compiled":
        opts = solver_options(solver, default=Dopri5(), allowed=[Dopri5])
    else:
        opts = solver_options(solver, default=ScipyIVP(), allowed=[ScipyIVP])
    given = {k: v for k, v in legacy.items() if v is not None}
    if given:
        deprecated(
            f"{where}({', '.join(f'{k}=' for k in given)})",
            f"{where}(solver={type(opts).__name__}({', '.join(f'{k}=...' for k in given)}))",
            stacklevel=5,
        )
        known = {f.name for f in dataclasses.fields(opts)}
        fields = {k: v for k, v in given.items() if k in known}  # ScipyIVP has no max_steps (never had)
        opts = opts.replace(**fields) if fields else opts
    assert isinstance(opts, (Dopri5, ScipyIVP))
    return opts, backend


def _horizon(strokes: float | None, duration: float | None, period: float) -> tuple[float, float]:
    """``(t_end [s], strokes)``: ``strokes`` is whole when the run is whole strokes (a ``duration``
    within 1e-9 of a whole number of periods counts as one), else ``duration / period``."""
    name, value = check_horizon(
        default=("strokes", DEFAULT_STROKES), integer={"strokes": True}, strokes=strokes, duration=duration
    )
    if name == "strokes":
        return value * period, float(value)
    count = value / period
    whole = round(count)
    if whole >= 1 and abs(count - whole) <= 1e-9 * count:
        return value, float(whole)
    return value, count


def _n_out(strokes: float, samples_per_stroke: int) -> int:
    """Output samples of a run of ``strokes`` strokes (whole: ``strokes * sps + 1``)."""
    return max(2, int(math.ceil(strokes * samples_per_stroke - 1e-9)) + 1)


def _check_size(model: str, params: SwimmerParams, strokes: Any, duration: Any, count: float, sps: int) -> None:
    """Refuse, before integrating, a run whose recorded output would not fit in memory.

    Per output sample: the states, the derived trajectory outputs (joint angles, rates and
    torques, positions) and the dense-output copies, estimated as ``2 (n_states + 3 n_joints + 10)``
    floats.
    """
    n = _n_out(count, sps)
    per = 2 * (n_states(model, params.n_links) + 3 * params.n_joints + 10) * 8
    given = f"strokes = {strokes!r}" if strokes is not None else f"duration = {duration!r} s"
    check_memory(
        float(n) * per,
        what=f"{given} ({n:.3g} output samples at samples_per_stroke = {sps})",
        remedy="give fewer strokes (or a shorter duration), or a smaller samples_per_stroke",
    )


def _resolve(params: Any, gait: Any) -> tuple[SwimmerParams, Gait]:
    if not isinstance(params, SwimmerParams):
        raise ParameterError(f"params must be a SwimmerParams, got {type(params).__name__}")
    g = as_gait(gait)
    g.check_joints(params.n_joints, params.joint_limit)
    return params, g


def _check_coverage(g: Gait, t_end: float) -> None:
    if isinstance(g, JointTrajectory) and not g.covers(t_end):
        raise ParameterError(
            f"the JointTrajectory covers {g.t[-1]:g} s but the run needs {t_end:g} s "
            "(give more samples or periodic=True)"
        )


# ---------------------------------------------------------------------------------------------
# packing and running the compiled kernels
# ---------------------------------------------------------------------------------------------


@dataclass
class _Item:
    """One simulation to run: its inputs and horizon."""

    params: SwimmerParams
    gait: Gait
    t_end: float
    strokes: float
    n_out: int


@dataclass
class _Packed:
    P: np.ndarray
    G: np.ndarray
    ppk: np.ndarray
    ppc: np.ndarray
    t_end: np.ndarray
    n_out: np.ndarray
    strokes: np.ndarray
    #: hybrid / Lighthill: the constant link-frame masses ``(n, 3N, 3N)``, the shared coupled
    #: added-mass table and its entries' positions (:func:`~aquarom.swimmer.hybrid_table.kernel_arrays`)
    Mc: np.ndarray | None = None
    TF: np.ndarray | None = None
    iu: np.ndarray | None = None


def _gait_tables(gaits: list[Gait], nj: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Joint tables ``(n, nj, TABLE_WIDTH)`` and padded spline arrays, vectorised per gait class."""
    n = len(gaits)
    G = np.zeros((n, nj, TABLE_WIDTH))
    by_cls: dict[type, list[int]] = {}
    for i, g in enumerate(gaits):
        by_cls.setdefault(type(g), []).append(i)
    pps: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    for cls, idx in by_cls.items():
        if cls in (SinusoidGait, BuehlerGait):
            gs: list[Any] = [gaits[i] for i in idx]
            scache: dict[tuple[Any, ...], np.ndarray] = {}
            scale = np.empty((len(gs), nj))
            for k, g in enumerate(gs):
                key = (g.mapping, g.joint_scale)
                if key not in scache:
                    scache[key] = _signs_and_scales(g.mapping, g.joint_scale, nj, cls.__name__)
                scale[k] = scache[key]
            tab = np.zeros((len(gs), nj, TABLE_WIDTH))
            tab[:, :, 0] = KIND_BUEHLER if cls is BuehlerGait else KIND_SINUSOID
            tab[:, :, 1] = scale * np.array([g.theta_offset for g in gs])[:, None]
            tab[:, :, 2] = scale * np.array([g.theta_max for g in gs])[:, None]
            tab[:, :, 3] = np.array([g.phase for g in gs])[:, None] * np.arange(nj)[None, :]
            tab[:, :, 4] = np.array([g.period for g in gs])[:, None]
            if cls is BuehlerGait:
                tab[:, :, 5] = np.array([g.duty for g in gs])[:, None]
            G[idx] = _derived_columns(tab.reshape(-1, TABLE_WIDTH)).reshape(tab.shape)
        else:
            for i in idx:
                G[i] = gaits[i].joint_table(nj)
                pps[i] = gaits[i].pp_arrays(nj)
    if pps:
        mk = max(k.size for k, _ in pps.values())
        mc = max(c.shape[1] for _, c in pps.values())
    else:
        mk, mc = 1, 1
    ppk = np.full((n, mk), np.inf)
    ppc = np.zeros((n, nj, mc, 4))
    for i, (k, c) in pps.items():
        ppk[i, : k.size] = k
        ppc[i, :, : c.shape[1]] = c
    return G, ppk, ppc


def _pack(model: str, items: Sequence[_Item]) -> _Packed:
    """Stack the inputs of simulations that share one number of links (hybrid: and one added-mass table)."""
    n = len(items)
    nj = items[0].params.n_links - 1
    P = np.empty((n, N_PARAMS))
    pcache: dict[int, np.ndarray] = {}
    hybrid = model in _SC_STATE_MODELS
    Mc = np.empty((n, 3 * (nj + 1), 3 * (nj + 1))) if hybrid else None
    TF = iu = None
    mcache: dict[int, np.ndarray] = {}
    for i, it in enumerate(items):
        key = id(it.params)
        if key not in pcache:
            pcache[key] = pack_params(it.params, model)
            if hybrid:
                from .hybrid_table import kernel_arrays

                slots, mc, TF, iu = kernel_arrays(it.params, model)
                for name, v in slots.items():
                    pcache[key][getattr(PARAM, name)] = v
                mcache[key] = mc
        P[i] = pcache[key]
        if Mc is not None:
            Mc[i] = mcache[key]
    G, ppk, ppc = _gait_tables([it.gait for it in items], nj)
    return _Packed(
        P,
        G,
        ppk,
        ppc,
        np.array([it.t_end for it in items], dtype=float),
        np.array([it.n_out for it in items], dtype=np.int64),
        np.array([it.strokes for it in items], dtype=float),
        Mc,
        TF,
        iu,
    )


_DRIVER: ModuleType | None = None


def _driver() -> ModuleType:
    """The compiled driver (imports numba on first use; checks the on-disk cache once)."""
    global _DRIVER
    if _DRIVER is None:
        from .kernels import driver

        driver.ensure_current()
        _DRIVER = driver
    return _DRIVER


def _run(
    model: str, pk: _Packed, sps: int, opts: Dopri5, threads: int | None, keep: bool
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Run the packed simulations: ``(metrics (n, N_METRICS), status (n,), info (n, N_INFO), y_keep)``."""
    K = _driver()
    n = pk.P.shape[0]
    metrics = np.full((n, N_METRICS), np.nan)
    status = np.full(n, -1, dtype=np.int64)
    info = np.zeros((n, N_INFO))
    ns = n_states(model, int(pk.P[0, PARAM.n_links]))
    y_keep = np.empty((n, int(pk.n_out[0]), ns)) if keep else np.empty((0, 1, ns))
    if model in _SC_STATE_MODELS:
        kern: Any = K.run_batch_hybrid
        head: tuple[Any, ...] = (pk.P, pk.G, pk.ppk, pk.ppc, pk.Mc, pk.TF, pk.iu)
    else:
        kern = K.run_batch
        head = (MODEL_CODES[model], pk.P, pk.G, pk.ppk, pk.ppc)
    args = (
        *head,
        pk.t_end,
        pk.n_out,
        pk.strokes,
        sps,
        opts.rtol,
        opts.atol,
        opts.first_step,
        opts.max_step,
        opts.max_steps,
        opts.max_abs,
        metrics,
        status,
        info,
        y_keep,
    )
    workers = max(1, int(threads) if threads else (os.cpu_count() or 1))
    if keep or workers == 1 or n < 2:
        kern(0, n, *args)
    else:
        chunk = max(1, min(64, -(-n // (workers * 4))))
        bounds = [(lo, min(n, lo + chunk)) for lo in range(0, n, chunk)]
        with ThreadPoolExecutor(max_workers=workers) as pool:
            list(pool.map(lambda b: kern(b[0], b[1], *args), bounds))
    return metrics, status, info, y_keep


# ---------------------------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------------------------


def _info(
    model: str, g: Gait, it: _Item, sps: int, opts: SolverOptions, backend: str, bp: np.ndarray, **run: Any
) -> dict[str, Any]:
    return {
        "model": MODEL_IDS[model],
        "solver": opts.describe_solver(),
        "backend": backend,
        "gait": g.describe_gait(),
        "strokes": int(it.strokes) if it.strokes == int(it.strokes) else it.strokes,
        "duration_s": it.t_end,
        "samples_per_stroke": sps,
        "period": g.period,
        "breakpoints": np.asarray(bp, dtype=float).tolist(),
        **run,
    }


def _result(
    params: SwimmerParams,
    g: Gait,
    model: str,
    it: _Item,
    t: np.ndarray,
    y: np.ndarray,
    reason: Reason,
    message: str,
    metrics: dict[str, float],
    info: dict[str, Any],
    extra_outputs: dict[str, tuple[np.ndarray, str]] | None = None,
) -> SwimResult:
    names, units = state_names(model, params.n_links)
    strokes = int(it.strokes) if it.strokes == int(it.strokes) else it.strokes
    if reason is not Reason.SUCCESS:
        return SwimResult(
            t,
            y,
            names,
            units,
            params,
            "failed",
            reason.describe(message),
            info=info,
            metrics={k: math.nan for k in METRICS},
            gait=g,
            model=model,
            strokes=strokes,
            reason=reason,
        )
    outputs, ounits = trajectory_outputs(params, g, model, t, y)
    for k, (v, u) in (extra_outputs or {}).items():
        outputs[k] = v
        ounits[k] = u
    return SwimResult(
        t,
        y,
        names,
        units,
        params,
        "success",
        "",
        outputs,
        ounits,
        info,
        metrics={k: float(metrics[k]) for k in METRICS},
        gait=g,
        model=model,
        strokes=strokes,
    )


def _compiled_result(
    params: SwimmerParams, g: Gait, model: str, it: _Item, sps: int, opts: Dopri5, pk: _Packed
) -> SwimResult:
    t0 = time.perf_counter()
    metrics, status, info_rows, y_keep = _run(model, pk, sps, opts, 1, keep=True)
    seconds = time.perf_counter() - t0
    code, row, y = int(status[0]), info_rows[0], y_keep[0]
    t = np.linspace(0.0, it.t_end, it.n_out)
    t[-1] = it.t_end
    t_reached = float(row[INFO.t_reached])
    info = _info(
        model,
        g,
        it,
        sps,
        opts,
        "compiled",
        g.breakpoints(it.t_end, params.n_joints),
        t_reached=t_reached,
        nfev=int(row[INFO.nfev]),
        nstep=int(row[INFO.nstep]),
        naccept=int(row[INFO.naccept]),
        nreject=int(row[INFO.nreject]),
        ncut=int(row[INFO.ncut]),
        seconds=seconds,
    )
    reason = _reason(code)
    if reason is not Reason.SUCCESS:
        valid = np.all(np.isfinite(y), axis=1)
        nv = int(np.argmin(valid)) if not valid.all() else valid.size
        return _result(params, g, model, it, t[:nv], y[:nv], reason, _status_text(code, t_reached), {}, info)
    extra = None
    if model in _SC_STATE_MODELS:
        ke = np.empty(y.shape[0])
        assert pk.Mc is not None and pk.TF is not None and pk.iu is not None
        _driver().hybrid.kinetic_energies(pk.P[0], pk.Mc[0], pk.TF, pk.iu, np.ascontiguousarray(y), ke)
        extra = {"kinetic_energy": (ke, "J")}
    return _result(params, g, model, it, t, y, reason, "", dict(zip(METRICS, metrics[0])), info, extra)


def _reason(code: int) -> Reason:
    from ..integrate.dopri5 import reason_of

    return reason_of(code)


def _status_text(code: int, t_reached: float) -> str:
    from ..integrate.dopri5 import status_message

    return status_message(code, t_reached, hint=False)


def _reference_field(model: str, params: SwimmerParams) -> Any:
    """The vector field of a reference-only model with the SC state (None: the reference's own):
    the compiled one (tabulated added mass) unless ``hybrid_added_mass="panel"`` asks for the
    direct panel solution (the numpy field); the decoupled limit runs the numpy field (it is the
    SC model, checked against the SC reference)."""
    if model == "hybrid":
        if params.hybrid_added_mass == "panel" or params.added_mass_coupling == "decoupled":
            from .hybrid import hybrid_rhs_reference

            return hybrid_rhs_reference
        from .hybrid_table import hybrid_rhs_compiled

        _driver()  # the compiled field shares the kernels' on-disk cache guard
        return hybrid_rhs_compiled
    if model == "lighthill":
        from .hybrid_table import lighthill_rhs_compiled

        _driver()
        return lighthill_rhs_compiled
    return None


def _energy_output(model: str, params: SwimmerParams, states: np.ndarray) -> dict[str, tuple[np.ndarray, str]]:
    """The hybrid's and Lighthill's extra output: the kinetic energy of bodies and fluid [J] per sample."""
    energy = _reference_energy(model)
    n = params.n_links + 2
    return {"kinetic_energy": (np.array([energy(params, y[:n], y[n : 2 * n]) for y in states]), "J")}


def _reference_energy(model: str) -> Any:
    if model == "hybrid":
        from .hybrid import hybrid_kinetic_energy

        return hybrid_kinetic_energy
    from .lighthill import lighthill_kinetic_energy

    return lighthill_kinetic_energy


def _check_initial_velocity(v: Any, backend: str) -> np.ndarray | None:
    """``initial_velocity`` as a float array ``(3,)``, or None for rest; refused before computing."""
    if v is None:
        return None
    try:
        arr = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        arr = np.array([math.nan])
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ParameterError(
            f"initial_velocity = {v!r} must be three finite numbers (u [m/s], w [m/s], omega [rad/s]), "
            "the central link's velocity at t = 0"
        )
    if backend != "reference" and np.any(arr != 0.0):
        raise ParameterError(
            f"initial_velocity = {v!r}: a swimmer that starts moving runs on backend='reference' only "
            "(the compiled kernels start from rest)"
        )
    return arr


def _reference_result(
    params: SwimmerParams,
    g: Gait,
    model: str,
    it: _Item,
    sps: int,
    opts: ScipyIVP,
    initial_velocity: np.ndarray | None = None,
) -> SwimResult:
    run = reference.integrate_reference(
        params,
        g,
        model=model,
        t_end=it.t_end,
        n_out=it.n_out,
        strokes=it.strokes,
        samples_per_stroke=sps,
        solver=opts,
        initial_velocity=initial_velocity,
        vector_field=_reference_field(model, params),
    )
    info = _info(
        model,
        g,
        it,
        sps,
        opts,
        "reference",
        run.breakpoints,
        t_reached=run.t_reached,
        nfev=run.nfev,
        seconds=run.seconds,
        **({} if initial_velocity is None else {"initial_velocity": [float(v) for v in initial_velocity]}),
    )
    extra = {"joint_reaction": (run.joint_reaction, "N")} if run.joint_reaction is not None else None
    if model in _SC_STATE_MODELS and run.reason is Reason.SUCCESS:
        extra = _energy_output(model, params, run.states)
    return _result(params, g, model, it, run.t, run.states, run.reason, run.message, run.metrics, info, extra)


# ---------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------


def simulate(
    params: SwimmerParams = TRIDENT,
    gait: Gait | str | Any = "rowing",
    *,
    model: str = "sc",
    strokes: int | None = None,
    duration: float | None = None,
    solver: Dopri5 | ScipyIVP | str | None = None,
    backend: str = "compiled",
    samples_per_stroke: int = DEFAULT_SAMPLES_PER_STROKE,
    period: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    first_step: float | None = None,
    max_step: float | None = None,
    max_steps: int | None = None,
    max_abs: float | None = None,
    initial_velocity: Sequence[float] | None = None,
) -> SwimResult:
    """Simulate the swimmer from rest (or pushed: ``initial_velocity``) under ``gait``.

    Parameters
    ----------
    params:
        Robot and fluid parameters (default: Table I, :data:`~aquarom.swimmer.TRIDENT`).
    gait:
        A gait object, a preset name from :data:`~aquarom.swimmer.GAITS`, a
        :class:`~aquarom.swimmer.JointTrajectory`, or a callable ``f(t) -> joint angles [rad]``
        (then give ``period`` [s]; it is sampled over one period and repeated).
    model:
        ``"sc"`` slender cylinder (dynamics, PD joints, motor limits), ``"pf"``
        potential flow (kinematic: the shape follows the gait exactly) or ``"hybrid"`` (SC's
        bodies, joints and drag with the potential flow's hydrodynamically coupled added mass,
        :mod:`aquarom.swimmer.hybrid`) or ``"lighthill"`` (Lighthill's elongated-body theory:
        strip added mass, the wake's momentum flux at the tail, SC's drag and joints,
        :mod:`aquarom.swimmer.lighthill`). These two have the SC state, joints, events and metrics,
        and a ``kinetic_energy`` output [J]; both run on either backend (compiled: the kernels'
        Dopri5 driver, :mod:`aquarom.swimmer.kernels.hybrid`). The coupled hybrid's direct panel
        solution (``SwimmerParams(hybrid_added_mass="panel")``) runs on ``backend="reference"`` only.
    strokes, duration:
        The run length: a whole number of gait periods, or a time [s]; give at most one
        (default: 10 strokes).
    solver:
        ``backend="compiled"``: a :class:`~aquarom.integrate.Dopri5` (default ``Dopri5()``:
        rtol 1e-6, atol 1e-9, a budget of 200 000 steps, blow-up at ``|state| > 1e6``).
        ``backend="reference"``: a :class:`~aquarom.integrate.ScipyIVP` (default RK45).
        The shorthands ``"dopri5"`` and ``"scipy:METHOD"`` are accepted.
    backend:
        ``"compiled"`` (the numba kernels) or ``"reference"`` (the plain numpy implementation
        of :mod:`aquarom.swimmer.reference` under :func:`scipy.integrate.solve_ivp`).
    samples_per_stroke:
        Output samples per stroke [-] (dense output; the metrics' peak values are taken over them;
        at least 2).
    period:
        The stroke period [s] of a gait given as a function of time.
    rtol, atol, first_step, max_step, max_steps, max_abs:
        Deprecated (aquarom 0.1): fields of the solver options, e.g. ``solver=Dopri5(rtol=1e-8)``
        (``rtol`` [-]; ``atol``, ``max_abs`` [each state's SI unit]; ``first_step``, ``max_step`` [s]).
    initial_velocity:
        The central link's velocity ``(u, w, omega)`` at t = 0 [m/s, m/s, rad/s] (default: rest;
        a nonzero one needs ``backend="reference"``). For ``model="pf"`` it fixes the conserved,
        nonzero world-frame impulse: ``xi = -A(r) r' + M_gg^-1 p``.

    Returns
    -------
    SwimResult
        ``status="failed"`` with a :class:`~aquarom.results.Reason`, the time reached and the
        remedy in the message if the integration failed; its metrics are then NaN.
    """
    _check_model(model)
    sps = _check_samples(samples_per_stroke)
    opts, backend = _solver(
        solver,
        backend,
        dict(rtol=rtol, atol=atol, first_step=first_step, max_step=max_step, max_steps=max_steps, max_abs=max_abs),
    )
    if callable(gait) and not isinstance(gait, (Gait, str)):
        gait = as_gait(gait, period=period)
    elif period is not None:
        raise ParameterError(
            f"period= is the stroke period of a gait given as a function of time; the gait {gait!r} has its own"
        )
    if model == "mujoco":
        return _mujoco(params, gait, strokes, duration, sps, solver, backend, initial_velocity)
    params, g = _resolve(params, gait)
    _check_hybrid_backend(model, backend, params)
    v0 = _check_initial_velocity(initial_velocity, backend)
    t_end, count = _horizon(strokes, duration, g.period)
    _check_size(model, params, strokes, duration, count, sps)
    _check_coverage(g, t_end)
    it = _Item(params, g, t_end, count, _n_out(count, sps))
    if backend == "reference":
        assert isinstance(opts, ScipyIVP)
        return _reference_result(params, g, model, it, sps, opts, v0)
    assert isinstance(opts, Dopri5)
    return _compiled_result(params, g, model, it, sps, opts, _pack(model, [it]))


def _mujoco(
    params: Any, gait: Any, strokes: Any, duration: Any, sps: int, solver: Any, backend: str, v0: Any
) -> SwimResult:
    """``model="mujoco"``: :func:`aquarom.swimmer.mujoco_model.simulate_mujoco` with its default fluid
    (:meth:`~aquarom.swimmer.mujoco_model.MujocoFluid.from_params`); MuJoCo steps with its own
    integrator, so a solver other than the default and a nonzero initial velocity are refused."""
    if backend != "compiled":
        raise ParameterError(
            f"model = 'mujoco' with backend = {backend!r}: MuJoCo is the only implementation; use backend='compiled'"
        )
    if solver is not None and solver != Dopri5():
        raise ParameterError(
            f"model = 'mujoco' with solver = {solver!r}: MuJoCo steps with its own integrator; set the step "
            "and integrator through aquarom.swimmer.mujoco_model.simulate_mujoco(fluid=MujocoFluid(timestep=...))"
        )
    if v0 is not None and np.any(np.asarray(v0, dtype=float) != 0.0):
        raise ParameterError(f"initial_velocity = {v0!r}: model = 'mujoco' starts from rest")
    from .mujoco_model import simulate_mujoco

    return simulate_mujoco(params, gait, strokes=strokes, duration=duration, samples_per_stroke=sps)


def _as_list(value: Any, scalar_types: tuple[type, ...]) -> list[Any] | None:
    if value is None:
        return None
    return [value] if isinstance(value, scalar_types) else list(value)


def _resolve_batch(
    plist: list[Any], glist: list[Any], slist: list[Any] | None, dlist: list[Any] | None, n: int, sps: int
) -> list[_Item]:
    """Validate and broadcast the batch inputs into ``n`` items."""
    gobjs = [GAITS[g] if isinstance(g, str) else g for g in glist]
    for k, p in enumerate(plist):
        if not isinstance(p, SwimmerParams):
            raise ParameterError(f"simulate_batch: params[{k}] must be a SwimmerParams, got {type(p).__name__}")
    for k, g in enumerate(gobjs):
        if not isinstance(g, Gait):
            raise ParameterError(f"simulate_batch: gaits[{k}] must be a Gait or a preset name, got {type(g).__name__}")
    for name, lst in (("strokes", slist), ("duration", dlist)):
        for k, v in enumerate(lst or []):
            try:
                check_horizon(integer={"strokes": True}, **{name: v})
            except ParameterError as exc:
                raise ParameterError(f"simulate_batch: {name}[{k}]: {exc}") from None

    def pick(lst: list[Any], i: int) -> Any:
        return lst[0] if len(lst) == 1 else lst[i]

    items: list[_Item] = []
    checked: set[tuple[int, int]] = set()
    horizons: dict[tuple[int, Any, Any], tuple[float, float]] = {}
    for i in range(n):
        p, g = pick(plist, i), pick(gobjs, i)
        s = pick(slist, i) if slist else None
        d = pick(dlist, i) if dlist else None
        key = (id(p), id(g))
        if key not in checked:
            if isinstance(g, (SinusoidGait, BuehlerGait)):
                # the range check of Gait.check_joints without numpy (thousands of gaits)
                sc = g.joint_scale
                m = max((abs(v) for v in sc), default=1.0) if sc else 1.0
                if sc and len(sc) != p.n_joints:
                    g.joint_table(p.n_joints)  # raises the standard message
                peak = m * (
                    abs(g.theta_offset) + abs(g.theta_max)
                    if isinstance(g, SinusoidGait)
                    else max(abs(g.theta_offset), abs(g.theta_max))
                )
                if peak > p.joint_limit + 1e-12:
                    try:
                        g.check_joints(p.n_joints, p.joint_limit)
                    except ParameterError as exc:
                        raise ParameterError(f"simulation {i}: {exc}") from None
            else:
                try:
                    _resolve(p, g)
                except ParameterError as exc:
                    raise ParameterError(f"simulation {i}: {exc}") from None
            checked.add(key)
        hkey = (id(g), s, d)
        if hkey not in horizons:
            t_end, count = _horizon(s, d, g.period)
            try:
                _check_coverage(g, t_end)
            except ParameterError as exc:
                raise ParameterError(f"simulation {i}: {exc}") from None
            horizons[hkey] = (t_end, count)
        t_end, count = horizons[hkey]
        items.append(_Item(p, g, t_end, count, _n_out(count, sps)))
    return items


def simulate_batch(
    params: SwimmerParams | Sequence[SwimmerParams] = TRIDENT,
    gaits: Sequence[Gait | str] | Gait | str = ("rowing",),
    *,
    model: str = "sc",
    strokes: int | Sequence[int] | None = None,
    duration: float | Sequence[float] | None = None,
    solver: Dopri5 | ScipyIVP | str | None = None,
    backend: str = "compiled",
    threads: int | None = None,
    samples_per_stroke: int = DEFAULT_SAMPLES_PER_STROKE,
    rtol: float | None = None,
    atol: float | None = None,
    first_step: float | None = None,
    max_step: float | None = None,
    max_steps: int | None = None,
    max_abs: float | None = None,
) -> BatchResult:
    """Run many simulations; the compiled kernel runs them in parallel threads (it releases the GIL).

    Parameters
    ----------
    params:
        One :class:`~aquarom.swimmer.SwimmerParams` (shared) or a sequence of ``n``.
    gaits:
        One gait (shared) or a sequence of ``n`` gaits (objects or preset names). At
        least one of ``params`` / ``gaits`` fixes ``n``; a single value is broadcast.
    model:
        ``"sc"``, ``"pf"``, ``"hybrid"`` or ``"lighthill"`` (one model per call; the hybrid's
        ``hybrid_added_mass="panel"`` with ``backend="reference"`` only).
    strokes, duration:
        The run length, one value or ``n`` of them, as for :func:`simulate`: whole strokes, or a
        time [s] (default 10 strokes).
    solver, backend, samples_per_stroke:
        As for :func:`simulate` (``samples_per_stroke`` [-] output samples per stroke); the same
        options give the same numbers as :func:`simulate`.
        ``backend="reference"`` runs :func:`simulate` once per simulation (slow).
    threads:
        Worker threads (default: all cores). Results do not depend on it.
    rtol, atol, first_step, max_step, max_steps, max_abs:
        Deprecated: fields of the solver options, e.g. ``solver=Dopri5(max_steps=10**6)``
        (``rtol`` [-]; ``atol``, ``max_abs`` [each state's SI unit]; ``first_step``, ``max_step`` [s]).

    Returns
    -------
    aquarom.results.BatchResult
        ``metrics[name]`` of shape ``(n,)`` (:data:`~aquarom.swimmer.METRICS`, plus each run's
        ``t_reached_s`` [s] and ``nfev``), ``reason`` ``(n,)``, ``message`` ``(n,)``, ``params``,
        ``inputs`` (the gaits); a run that failed has NaN metrics (but its ``t_reached_s`` and
        ``nfev``) and its reason, the others are unaffected.
    """
    _check_model(model)
    sps = _check_samples(samples_per_stroke)
    opts, backend = _solver(
        solver,
        backend,
        dict(rtol=rtol, atol=atol, first_step=first_step, max_step=max_step, max_steps=max_steps, max_abs=max_abs),
        where="simulate_batch",
    )
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1):
        raise ParameterError(f"threads = {threads!r} must be a positive integer or None")
    plist = [params] if isinstance(params, SwimmerParams) else list(params)
    glist = [gaits] if isinstance(gaits, (Gait, str)) else list(gaits)
    slist = _as_list(strokes, (int, np.integer, float))
    dlist = _as_list(duration, (int, np.integer, float))
    if slist is not None and dlist is not None:
        raise ParameterError("give one run length, not strokes and duration")
    lists = [("params", plist), ("gaits", glist)] + [
        (k, v) for k, v in (("strokes", slist), ("duration", dlist)) if v is not None
    ]
    n = max(len(lst) for _, lst in lists)
    for name, lst in lists:
        if len(lst) == 0:
            raise ParameterError(f"simulate_batch: {name} is empty")
        if len(lst) not in (1, n):
            raise ParameterError(f"simulate_batch: {name} has {len(lst)} entries, expected 1 or {n}")
    items = _resolve_batch(plist, glist, slist, dlist, n, sps)
    for it in items:
        _check_hybrid_backend(model, backend, it.params)
    info: dict[str, Any] = {
        "model": MODEL_IDS[model],
        "solver": opts.describe_solver(),
        "backend": backend,
        "samples_per_stroke": sps,
        "threads": threads,
    }
    units = {**METRIC_UNITS, **BATCH_EXTRA_UNITS}
    t0 = time.perf_counter()
    if model == "mujoco":
        runs = [
            _mujoco(
                it.params,
                it.gait,
                it.strokes if it.strokes == int(it.strokes) else None,
                None if it.strokes == int(it.strokes) else it.t_end,
                sps,
                solver,
                backend,
                None,
            )
            for it in items
        ]
        info["seconds"] = time.perf_counter() - t0
        out = BatchResult.from_results(
            runs, batch_metric_functions(), metric_units=units, inputs=[it.gait for it in items], info=info
        )
        for k in BATCH_EXTRA_UNITS:
            out.metrics[k][:] = [_extra(r, k) for r in runs]
        return out
    if backend == "reference":
        assert isinstance(opts, ScipyIVP)
        runs = [_reference_result(it.params, it.gait, model, it, sps, opts) for it in items]
        info["seconds"] = time.perf_counter() - t0
        out = BatchResult.from_results(
            runs, batch_metric_functions(), metric_units=units, inputs=[it.gait for it in items], info=info
        )
        for k in BATCH_EXTRA_UNITS:  # the solver figures of a failed run are meaningful too
            out.metrics[k][:] = [_extra(r, k) for r in runs]
        return out
    assert isinstance(opts, Dopri5)
    metrics = np.full((n, N_METRICS), np.nan)
    status_code = np.full(n, -1, dtype=np.int64)
    info_rows = np.zeros((n, N_INFO))
    groups: dict[Any, list[int]] = {}
    for i, it in enumerate(items):
        groups.setdefault(_group_key(model, it.params), []).append(i)
    for idx in groups.values():
        m, st, inf, _ = _run(model, _pack(model, [items[i] for i in idx]), sps, opts, threads, keep=False)
        metrics[idx] = m
        status_code[idx] = st
        info_rows[idx] = inf
    info["seconds"] = time.perf_counter() - t0
    reasons = [_reason(int(c)) for c in status_code]
    t_reached = info_rows[:, INFO.t_reached]
    message = tuple(
        "" if r is Reason.SUCCESS else r.describe(_status_text(int(c), float(t_reached[i])))
        for i, (r, c) in enumerate(zip(reasons, status_code))
    )
    values = {k: metrics[:, j].copy() for j, k in enumerate(METRICS)}
    values["t_reached_s"] = t_reached.copy()
    values["nfev"] = info_rows[:, INFO.nfev].copy()
    return BatchResult(
        values,
        np.array([int(r) for r in reasons], dtype=np.int16),
        message,
        metric_units=units,
        params=tuple(it.params for it in items),
        inputs=tuple(it.gait for it in items),
        info=info,
    )


def _group_key(model: str, p: SwimmerParams) -> Any:
    """Simulations run together share their number of links and (coupled hybrid) their added-mass table."""
    if model == "hybrid" and p.added_mass_coupling == "coupled":
        from .hybrid import _key

        return (p.n_links, _key(p))
    return p.n_links


def _extra(r: SwimResult, name: str) -> float:
    return float(r.info["t_reached"] if name == "t_reached_s" else r.info["nfev"])


def batch_metric_functions() -> dict[str, Any]:
    """``name -> f(result)`` for :meth:`aquarom.results.BatchResult.from_results` of single
    :func:`simulate` runs: the slow path :func:`simulate_batch` is tested against."""
    funcs: dict[str, Any] = {k: (lambda r, k=k: r.metrics[k]) for k in METRICS}
    for k in BATCH_EXTRA_UNITS:
        funcs[k] = lambda r, k=k: _extra(r, k)
    return funcs
