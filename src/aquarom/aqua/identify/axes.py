"""All axes of one recording in one call, and the command-to-axis map checked against the data.

The axes of the AQUA model are decoupled (each axis has its own filter, flipper moment and
body), so :func:`fit_axes` fits each axis of a multi-axis
:class:`~aquarom.aqua.recording.Recording` independently with :func:`~aquarom.aqua.identify.fit`,
in threads (the compiled kernels release the GIL), and returns an :class:`AxesFit`.

Command-to-axis map (:func:`check_command_map`)
    Before fitting, each axis' rate (the angle differenced over 0.1 s) is regressed by least
    squares on *every* recorded command, each passed through the first-order lag of the axis'
    starting model (time constant ``tau + I/C1``: the command filter and the body) as a proxy
    of the fitted input, plus a constant. The share of each command in the explained variance
    (``var(beta_c u_c) / sum_c var(beta_c u_c)``) says which command moves the axis; the
    learned map takes the largest share. A declared map (default: each axis its own command)
    contradicts the data when, for an axis, another command's share exceeds
    :data:`CONTRADICTION_SHARE` (0.5) while the declared one's is below
    :data:`DECLARED_MIN_SHARE` (0.2), and the regression explains the rate (R^2 above 0.2);
    :func:`fit_axes` then refuses with an error naming the axes, the shares and the remedy.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import ParameterError
from ...optimize.blas import with_single_threaded_blas
from ..logs import Experiment
from ..params import AXES, AxisModel, preset
from ..recording import AXES_ORDER, Recording, load_recording
from .results import FitResult

__all__ = ["CONTRADICTION_SHARE", "DECLARED_MIN_SHARE", "CommandMap", "AxesFit", "check_command_map", "fit_axes"]

#: Another command's share of an axis' explained rate variance above which a declared map can be contradicted.
CONTRADICTION_SHARE = 0.5
#: The declared command's share below which it is contradicted.
DECLARED_MIN_SHARE = 0.2
_MIN_R2 = 0.2


@dataclass(frozen=True)
class CommandMap:
    """The command-to-axis map: declared, learned from the data, and the evidence.

    Attributes
    ----------
    declared: ``{axis: command}`` as given (or each axis its own command).
    learned: ``{axis: command}`` with the largest share of the axis' explained rate variance.
    shares: ``{axis: {command: share [-]}}`` (summing to 1 per axis).
    r2: ``{axis: R^2 [-]}`` of the regression of the axis' rate on all commands.
    contradictions: the axes whose declared command the data contradict.
    """

    declared: dict[str, str]
    learned: dict[str, str]
    shares: dict[str, dict[str, float]]
    r2: dict[str, float]
    contradictions: tuple[str, ...] = ()

    @property
    def consistent(self) -> bool:
        """Whether the data agree with the declared map."""
        return not self.contradictions

    def message(self) -> str:
        """One sentence naming each contradicted axis, the shares and the remedy (empty if consistent)."""
        if not self.contradictions:
            return ""
        parts = []
        for a in self.contradictions:
            d, lr = self.declared[a], self.learned[a]
            parts.append(
                f"axis {a} is declared to follow the {d} command, but the data say {lr} "
                f"({self.shares[a][lr]:.2f} of its explained rate variance against {self.shares[a].get(d, 0.0):.2f} "
                f"for {d}, R^2 = {self.r2[a]:.2f})"
            )
        fix = ", ".join(f"{a}={self.learned[a]}" for a in self.contradictions)
        return (
            "the declared command-to-axis map contradicts the data: "
            + "; ".join(parts)
            + f". Remedy: map the commands as the data say (command_map / --command-map {fix}) or fix the "
            "recording's column names"
        )

    def to_dict(self) -> dict[str, Any]:
        """The map as a dict (JSON-ready)."""
        return {
            "declared": dict(self.declared),
            "learned": dict(self.learned),
            "shares": {a: dict(s) for a, s in self.shares.items()},
            "r2": dict(self.r2),
            "contradictions": list(self.contradictions),
            "consistent": self.consistent,
            "rule": f"contradicted when another command's share > {CONTRADICTION_SHARE} and the declared one's < "
            f"{DECLARED_MIN_SHARE} (R^2 > {_MIN_R2})",
        }


def _lag(u: np.ndarray, t: np.ndarray, tau: float) -> np.ndarray:
    """``u`` through a first-order lag of time constant ``tau`` [s] at the median sample interval of ``t`` [s]."""
    from scipy.signal import lfilter

    dt = float(np.median(np.diff(t)))
    a = 1.0 - math.exp(-dt / tau)
    return lfilter([a], [1.0, -(1.0 - a)], u, zi=[(1.0 - a) * float(u[0])])[0]


def _rate(t: np.ndarray, angle: np.ndarray, window: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Angle differenced over ``window`` [s] and the times it belongs to."""
    k = max(1, int(np.searchsorted(t - t[0], window)))
    if t.size <= k + 2:
        k = 1
    r = (angle[k:] - angle[:-k]) / (t[k:] - t[:-k])
    return r, 0.5 * (t[k:] + t[:-k])


@with_single_threaded_blas
def check_command_map(
    recording: Recording | Sequence[Recording],
    declared: Mapping[str, str] | None = None,
    *,
    axes: Iterable[str] | None = None,
    models: Mapping[str, AxisModel] | None = None,
) -> CommandMap:
    """Learn the command-to-axis map from ``recording`` and check ``declared`` against it (see the module
    docstring). Does not raise on a contradiction: :attr:`CommandMap.contradictions` lists them."""
    recs = [recording] if isinstance(recording, Recording) else list(recording)
    if not recs:
        raise ParameterError("check_command_map needs at least one recording")
    axes_l = list(axes) if axes is not None else list(recs[0].axes)
    commands = [c for c in AXES_ORDER if all(c in r.commands for r in recs)]
    declared_d = {a: (declared or {}).get(a, a) for a in axes_l}
    shares: dict[str, dict[str, float]] = {}
    learned: dict[str, str] = {}
    r2s: dict[str, float] = {}
    contradictions = []
    for a in axes_l:
        m = (models or {}).get(a) or preset(a)
        tau = m.filter.tau + m.body.inertia / max(m.body.c1, 1e-9)
        ys, X = [], []
        for r in recs:
            if a not in r.angles:
                raise ParameterError(f"axis {a!r}: {r.name} has no angle column '{a}_deg'")
            rate, tm = _rate(r.t, r.angles[a])
            cols = [np.interp(tm, r.t, _lag(r.commands[c], r.t, tau)) for c in commands]
            ys.append(rate)
            X.append(np.column_stack(cols + [np.ones_like(tm)]))
        y = np.concatenate(ys)
        A = np.vstack(X)
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        fitted = A @ coef
        ss_tot = float(np.sum((y - y.mean()) ** 2))
        r2 = 1.0 - float(np.sum((y - fitted) ** 2)) / ss_tot if ss_tot > 0 else 0.0
        contrib = np.array([float(np.var(A[:, i] * coef[i])) for i in range(len(commands))])
        tot = float(contrib.sum())
        sh = {c: (float(contrib[i] / tot) if tot > 0 else 0.0) for i, c in enumerate(commands)}
        shares[a] = sh
        r2s[a] = r2
        learned[a] = max(sh, key=lambda c: sh[c]) if sh else declared_d[a]
        d = declared_d[a]
        if d not in commands:
            raise ParameterError(
                f"command map: axis {a} is declared to follow the {d!r} command, which is not recorded "
                f"(commands: {', '.join(commands) or 'none'})"
            )
        if r2 > _MIN_R2 and sh[learned[a]] > CONTRADICTION_SHARE and sh[d] < DECLARED_MIN_SHARE:
            contradictions.append(a)
    return CommandMap(declared_d, learned, shares, r2s, tuple(contradictions))


@dataclass(frozen=True)
class AxesFit:
    """The per-axis results of :func:`fit_axes`.

    Attributes
    ----------
    results: ``{axis: FitResult}`` in the order roll, pitch, yaw.
    command_map: the checked command-to-axis map (``None`` when not checked).
    sources: provenance of each recording (name, SHA-256, time range [s]).
    seconds: wall time of the whole call [s].
    """

    results: dict[str, FitResult]
    command_map: CommandMap | None
    sources: tuple[dict[str, Any], ...] = ()
    seconds: float = 0.0
    options: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, axis: str) -> FitResult:
        """The result of ``axis``."""
        return self.results[axis]

    def __iter__(self) -> Iterator[str]:
        """The fitted axes."""
        return iter(self.results)

    def __len__(self) -> int:
        """The number of fitted axes [-]."""
        return len(self.results)

    @property
    def axes(self) -> tuple[str, ...]:
        """The fitted axes."""
        return tuple(self.results)

    def to_dict(self) -> dict[str, Any]:
        """Everything as a dict (JSON-ready): per-axis fits, the map, the sources."""
        return {
            "axes": list(self.results),
            "fits": {a: r.to_dict() for a, r in self.results.items()},
            "command_map": self.command_map.to_dict() if self.command_map else None,
            "sources": list(self.sources),
            "seconds": self.seconds,
        }


def _as_recordings(recording: Any) -> list[Recording]:
    if isinstance(recording, (str, Path)):
        return [load_recording(recording)]
    if isinstance(recording, Recording):
        return [recording]
    recs = [load_recording(r) if isinstance(r, (str, Path)) else r for r in recording]
    if not recs or not all(isinstance(r, Recording) for r in recs):
        raise ParameterError("recording must be a Recording, a path or a sequence of them")
    return recs


@with_single_threaded_blas
def fit_axes(
    recording: Recording | str | Path | Sequence[Recording | str | Path],
    model: AxisModel | Mapping[str, AxisModel] | None = None,
    *,
    axes: Iterable[str] | str = "all",
    command_map: Mapping[str, str] | None = None,
    check_map: bool = True,
    workers: int | None = None,
    jacobian: str = "sensitivities",
    **fit_kwargs: Any,
) -> AxesFit:
    """Fit every axis of one (or several) multi-axis recordings, independently, in one call.

    Parameters
    ----------
    recording:
        A :class:`~aquarom.aqua.recording.Recording`, a path to one, or several (fitted jointly per axis).
    model:
        Starting models: ``{axis: AxisModel}`` (missing axes: their preset) or ``None`` (each axis' preset).
    axes:
        The axes to fit, e.g. ``("roll", "pitch", "yaw")``, or ``"all"`` (default: every axis with an angle
        column and, through ``command_map`` (default: its own), a command column in every recording).
    command_map:
        ``{axis: command axis}``: which command column drives each axis (default: its own).
    check_map:
        Check the map against the data first and refuse a contradicted one (see the module docstring).
    workers:
        Threads [-] (default: one per axis, at most the CPU count; 1: sequential).
    jacobian:
        The optimiser's Jacobian of every axis' fit (see :func:`~aquarom.aqua.identify.fit`): ``"sensitivities"``
        (default here: forward sensitivities, one compiled run per log instead of one per free parameter;
        finite differences where they do not apply) or ``"differences"`` (the single-axis fit's default).
    **fit_kwargs:
        Passed on to :func:`~aquarom.aqua.identify.fit` for every axis (``free``, ``segment_s``, ``bootstrap``, ...).
    """
    from .driver import fit

    t0 = time.perf_counter()
    recs = _as_recordings(recording)
    if isinstance(axes, str):
        if axes != "all":
            raise ParameterError(f"axes = {axes!r} is not valid: give 'all' or a sequence of {', '.join(AXES)}")
        # every axis with an angle and (through the map, default its own) a command in every recording
        axes_l = [
            a for a in AXES_ORDER if all(a in r.angles and (command_map or {}).get(a, a) in r.commands for r in recs)
        ]
    else:
        axes_l = list(dict.fromkeys(axes))
    bad = [a for a in axes_l if a not in AXES]
    if bad or not axes_l:
        raise ParameterError(f"axes {bad or '(none)'} are not valid: choose from {', '.join(AXES)}")
    for r in recs:
        missing = [a for a in axes_l if a not in r.angles]
        if missing:
            raise ParameterError(
                f"axes {', '.join(missing)}: {r.name} has no angle column for them; it records {', '.join(r.axes)}"
            )
    if isinstance(model, AxisModel):
        if len(axes_l) != 1 or model.axis != axes_l[0]:
            raise ParameterError("model: give {axis: AxisModel} for several axes (one AxisModel fits one axis)")
        models = {model.axis: model}
    else:
        models = dict(model or {})
    for a, m in models.items():
        if not isinstance(m, AxisModel) or m.axis != a:
            raise ParameterError(f"model for axis {a!r} must be an AxisModel of that axis")
    models = {a: models.get(a) or preset(a) for a in axes_l}
    cmap = {a: (command_map or {}).get(a, a) for a in axes_l}
    bad_map = [f"{a}={c}" for a, c in cmap.items() if c not in AXES or not all(c in r.commands for r in recs)]
    if bad_map:
        raise ParameterError(
            f"command_map {', '.join(bad_map)}: no such command column in the recording(s); recorded: "
            + ", ".join(sorted(set.intersection(*(set(r.commands) for r in recs))))
        )
    checked = None
    if check_map:
        checked = check_command_map(recs, cmap, axes=axes_l, models=models)
        if checked.contradictions:
            raise ParameterError(checked.message())
    exps: dict[str, list[Experiment]] = {a: [r.experiment(a, cmap[a]) for r in recs] for a in axes_l}
    n_workers = workers if workers is not None else min(len(axes_l), os.cpu_count() or 1)
    if not (isinstance(n_workers, int) and n_workers >= 1):
        raise ParameterError(f"workers = {workers!r} must be an integer >= 1")

    def one(a: str) -> FitResult:
        return fit(exps[a], models[a], jacobian=jacobian, **fit_kwargs)

    if n_workers == 1 or len(axes_l) == 1:
        results = {a: one(a) for a in axes_l}
    else:
        with ThreadPoolExecutor(max_workers=n_workers) as pool:
            futures = {a: pool.submit(one, a) for a in axes_l}
            results = {a: futures[a].result() for a in axes_l}
    sources = tuple(
        {
            "name": r.name,
            "sha256": r.sha256,
            "t_start_s": float(r.t[0]),
            "t_end_s": float(r.t[-1]),
            "samples": int(r.t.size),
            "command_map": dict(cmap),
        }
        for r in recs
    )
    return AxesFit(
        results,
        checked,
        sources,
        time.perf_counter() - t0,
        {"jacobian": jacobian}
        | {k: v for k, v in fit_kwargs.items() if isinstance(v, (int, float, str, bool, type(None)))},
    )
