"""Optimise any metric of any batch-evaluated model over bounded parameters.

:func:`optimize` maximises or minimises one metric returned by a *batch
evaluator* (the same callable a sweep uses, :mod:`aquarom.optimize.evaluator`:
``evaluate(points) -> BatchResult``, or the older ``(metrics, status, message)``)
with Nelder–Mead (local, as in the Trident paper) or CMA-ES (global), from one or
several starts.

Multi-start: start 0 is ``x0`` (default: the centre of the box), the others are
a Latin hypercube sample of the box (seeded). The starts run in lock step, so
each round evaluates one point per running Nelder–Mead start (or one
generation per CMA-ES start) in a single batch call.

Every evaluation is kept in the history (round, start, kind of step, the
parameters, the metric, status, the failure :class:`~aquarom.results.Reason`, message);
:meth:`OptimizationResult.failures` counts the failed evaluations by cause. A
successful run whose metric is not finite counts as failed (``non_finite``). With
``journal=PATH`` each round is
appended to a JSON-lines file and flushed to disk before the optimisers see the
values; re-running with the same journal replays the stored rounds (no
evaluation repeated: both optimisers are deterministic given their values) and
continues where the run stopped (a journal written before reasons were recorded
replays its failures as ``model_error``).
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..dataio import describe_file
from ..errors import ForeignFileError, ParameterError, StoreError
from ..jsonutil import to_jsonable
from ..plotting import subplots
from ..results import Reason
from .cmaes import CMAES
from .evaluator import BatchEvaluator, as_batch_result
from .nelder_mead import NelderMead
from .space import Space

__all__ = ["optimize", "OptimizationResult", "METHODS", "plot_convergence", "check_journal"]

METHODS = ("nelder-mead", "cma-es")


@dataclass
class OptimizationResult:
    """The outcome of :func:`optimize`.

    Attributes
    ----------
    x: best parameters found, ``{name: value}`` (SI).
    value: the metric at ``x`` (its own sign, not negated).
    metric, direction, method: what was optimised and how.
    n_evals: evaluations in total (all starts).
    converged: whether the start that found ``x`` met its tolerances.
    stop_reason: why that start stopped.
    starts: per start ``{"start", "x0", "x", "value", "n_evals", "stop_reason", "converged"}``.
    history: every evaluation, a :class:`pandas.DataFrame` with columns ``eval, round, start,
        kind, <parameters>, value, objective, status, reason, message, best_so_far`` (``reason``:
        the :class:`~aquarom.results.Reason` label, ``"success"`` for a good evaluation).
    space: the search space.
    info: settings and timings.
    """

    x: dict[str, float]
    value: float
    metric: str
    direction: str
    method: str
    n_evals: int
    converged: bool
    stop_reason: str
    starts: list[dict[str, Any]]
    history: Any
    space: Space
    info: dict[str, Any] = field(default_factory=dict)

    def failures(self) -> dict[str, int]:
        """Failed evaluations counted by cause, most frequent first (``{"max_steps": 2}``; empty if none)."""
        h = self.history
        if not len(h):
            return {}
        bad = h.loc[h["reason"] != Reason.SUCCESS.label, "reason"].value_counts()
        return {str(k): int(v) for k, v in bad.items()}

    def to_dict(self, with_history: bool = False) -> dict[str, Any]:
        """JSON-ready summary (with every evaluation if ``with_history``)."""
        d = {
            "metric": self.metric,
            "direction": self.direction,
            "method": self.method,
            "x": self.x,
            "value": self.value,
            "n_evals": self.n_evals,
            "converged": self.converged,
            "stop_reason": self.stop_reason,
            "failures": self.failures(),
            "starts": self.starts,
            "space": self.space.to_dict(),
            "info": self.info,
        }
        if with_history:
            d["history"] = self.history.to_dict(orient="records")
        return to_jsonable(d)

    def plot_convergence(self, ax: Any = None, *, title: str | None = None) -> Any:
        """Metric per evaluation and the best so far; returns the Axes."""
        return plot_convergence(self.history, metric=self.metric, direction=self.direction, ax=ax, title=title)


def plot_convergence(
    history: Any, *, metric: str = "value", direction: str = "max", ax: Any = None, title: str | None = None
) -> Any:
    """Convergence plot of a history table (``eval``, ``value``, ``status``, ``start``, ``best_so_far``).

    Draws into ``ax``, or into a new figure from :func:`aquarom.plotting.subplots`; returns the Axes.
    """
    if ax is None:
        _, ax = subplots(figsize=(6, 3.5))
    h = history
    ok = h["status"].to_numpy() == "success"
    for s in sorted(set(h["start"])):
        m = (h["start"].to_numpy() == s) & ok
        ax.plot(
            h["eval"].to_numpy()[m],
            h["value"].to_numpy()[m],
            ".",
            ms=4,
            alpha=0.6,
            label=f"start {s}" if len(set(h["start"])) > 1 else "evaluations",
        )
    if (~ok).any():
        fy = np.nanmin(h["value"].to_numpy()[ok]) if ok.any() else 0.0
        ax.plot(
            h["eval"].to_numpy()[~ok], np.full((~ok).sum(), fy), "x", color="red", label=f"failed ({int((~ok).sum())})"
        )
    ax.step(h["eval"], h["best_so_far"], where="post", color="k", lw=1.4, label="best so far")
    ax.set_xlabel("evaluation")
    ax.set_ylabel(f"{metric} ({'maximised' if direction == 'max' else 'minimised'})")
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return ax


#: the first line of every optimisation journal says ``{"format": JOURNAL_FORMAT, "version": ..., "settings": ...}``
JOURNAL_FORMAT = "aquarom-optimize-journal"
JOURNAL_VERSION = 1


def check_journal(path: str | Path) -> tuple[dict[str, Any] | None, list[str]]:
    """Identify an optimisation journal, reading only: ``(header, lines)``, or ``(None, [])`` for a new one.

    A missing or empty file is a new journal. Anything else must start with the journal header
    line (``{"format": "aquarom-optimize-journal", ...}``) of a version this aquarom reads: a binary
    file, another JSON document or a torn header is a :class:`~aquarom.errors.ForeignFileError`
    naming the file (left unchanged).
    """
    path = Path(path)
    expected = (
        f'expected an optimisation journal (JSON lines, first line {{"format": "{JOURNAL_FORMAT}", ...}}, '
        "written by optimize(journal=...) / 'swimmer optimize --journal')"
    )
    if path.is_dir():
        raise ForeignFileError(f"{path} is a directory, not an optimisation journal; {expected}")
    if not path.exists() or path.stat().st_size == 0:
        return None, []
    what = describe_file(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
        first = json.loads(lines[0])
    except (UnicodeDecodeError, ValueError, IndexError) as exc:
        raise ForeignFileError(
            f"{path} is {what}, not an optimisation journal; {expected}; use another --journal file"
        ) from exc
    if not isinstance(first, dict) or first.get("format") != JOURNAL_FORMAT or "settings" not in first:
        raise ForeignFileError(
            f"{path} is {what} but not an optimisation journal (its first line is not the journal "
            f"header); {expected}; use another --journal file"
        )
    if int(first.get("version", 1)) > JOURNAL_VERSION:
        raise ForeignFileError(
            f"{path} was written by a newer aquarom (journal version {first['version']}; this aquarom "
            f"reads up to {JOURNAL_VERSION}); upgrade aquarom or use another --journal file"
        )
    return first, lines


class _Journal:
    """Append-only JSON-lines record of evaluation rounds (fsync'd), replayed on resume."""

    def __init__(self, path: Path, header: dict[str, Any]) -> None:
        self.path = Path(path)
        self.rounds: list[dict[str, Any]] = []
        header = to_jsonable(header)
        first, lines = check_journal(self.path)
        if first is not None:
            if first.get("settings") != header:
                raise StoreError(
                    f"{self.path} is the journal of a different optimisation (other settings, parameters or bounds); "
                    "use another file or delete it"
                )
            good = 0
            for line in lines[1:]:
                try:
                    rec = json.loads(line)
                except ValueError:
                    break  # a torn last line from a crash: recompute that round
                if not isinstance(rec, dict) or not {"points", "values", "status", "message"} <= set(rec):
                    break  # not a whole round record: recompute from here
                self.rounds.append(rec)
                good += 1
            if good < len(lines) - 1:
                bad = len(lines) - 1 - good
                if bad > 1:  # a crash tears at most the last line: more is not ours to cut
                    raise ForeignFileError(
                        f"{self.path}: journal line {good + 2} is not a round record and {bad - 1} more line(s) "
                        "follow it: the journal was edited or appended to by something else; use another --journal file"
                    )
                with open(self.path, "w") as fh:
                    fh.write("\n".join(lines[: good + 1]) + "\n")
                    fh.flush()
                    os.fsync(fh.fileno())
        else:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            with open(self.path, "w") as fh:
                fh.write(json.dumps({"format": JOURNAL_FORMAT, "version": JOURNAL_VERSION, "settings": header}) + "\n")
                fh.flush()
                os.fsync(fh.fileno())
        self._next = 0

    def replay(self, points: np.ndarray) -> dict[str, Any] | None:
        if self._next >= len(self.rounds):
            return None
        rec = self.rounds[self._next]
        stored = np.asarray(rec["points"], float)
        if stored.shape != points.shape or not np.allclose(stored, points, rtol=0, atol=1e-9):
            raise StoreError(
                f"{self.path}: round {self._next + 1} of the journal does not match what the optimiser asks; "
                "the journal was made with other settings or edited"
            )
        self._next += 1
        return rec

    def append(self, rec: dict[str, Any]) -> None:
        with open(self.path, "a") as fh:
            fh.write(json.dumps(to_jsonable(rec), allow_nan=False) + "\n")
            fh.flush()
            os.fsync(fh.fileno())


def optimize(
    evaluate: BatchEvaluator,
    space: Space | Mapping[str, tuple[float, float]],
    metric: str,
    *,
    direction: str = "max",
    method: str = "nelder-mead",
    x0: Mapping[str, float] | Sequence[float] | None = None,
    starts: int = 1,
    extra_starts: Sequence[Mapping[str, float]] | None = None,
    seed: int = 0,
    max_evals: int = 400,
    step: float = 0.1,
    xatol: float = 1e-3,
    fatol: float = 1e-6,
    sigma0: float = 0.25,
    popsize: int | None = None,
    fixed: Mapping[str, float] | None = None,
    journal: str | Path | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> OptimizationResult:
    """Maximise (``direction="max"``) or minimise ``metric`` over ``space``.

    Parameters
    ----------
    evaluate:
        Batch evaluator ``evaluate(points) -> BatchResult`` (or ``(metrics, status, message)``);
        ``points`` maps each parameter of ``space`` (plus ``fixed``) to an ``(n,)`` array of SI values.
    space:
        The parameters and their bounds [SI unit of each parameter], or ``{name: (lower, upper)}``.
    metric:
        Which returned metric to optimise.
    method:
        ``"nelder-mead"`` (local; the paper's) or ``"cma-es"`` (global).
    x0:
        Start of the first start [SI unit of each parameter], default the centre of the box.
    starts:
        Number of starts (the others: a seeded Latin hypercube sample of the box).
    extra_starts:
        More starts (``{name: value}`` [SI unit of each parameter]; names not given take ``x0``'s or the centre's
        value), run after the first and before the sampled ones, e.g. the best point of a
        sweep (:func:`aquarom.swimmer.workbench.optimize_from_sweep`).
    max_evals:
        Most evaluations per start [-].
    step:
        Nelder–Mead initial simplex edge, fraction of each range [-].
    xatol, fatol:
        Tolerances: on the unit box [-], and on the metric [unit of the metric].
    sigma0, popsize:
        CMA-ES initial step (fraction of each range) [-] and population size.
    fixed:
        Values passed to ``evaluate`` for every point but not optimised [SI unit of each parameter].
    journal:
        JSON-lines file recording each round durably; an existing journal of the same
        optimisation is replayed and continued.
    progress:
        Called after each round with ``{"evals", "best", "round"}``.
    """
    if not isinstance(space, Space):
        space = Space.from_bounds(space)
    if direction not in ("max", "min"):
        raise ParameterError(f"direction = {direction!r} must be 'max' or 'min'")
    method = method.lower().replace("_", "-")
    if method in ("nm", "neldermead"):
        method = "nelder-mead"
    if method in ("cma", "cmaes"):
        method = "cma-es"
    if method not in METHODS:
        raise ParameterError(f"method = {method!r} is not valid: must be one of {', '.join(METHODS)}")
    if int(starts) < 1:
        raise ParameterError(f"starts = {starts} must be >= 1")
    if int(max_evals) < space.dim + 1:
        raise ParameterError(f"max_evals = {max_evals} must be >= {space.dim + 1} (one simplex)")
    fixed = dict(fixed or {})
    clash = set(fixed) & set(space.names)
    if clash:
        raise ParameterError(f"parameter {sorted(clash)[0]!r} is both optimised and fixed")
    sign = -1.0 if direction == "max" else 1.0
    u0 = space.to_unit(space.vector(x0) if x0 is not None else space.centre())
    starts_u = [u0]
    base_x = space.from_unit(u0[None, :])[0]
    for extra in extra_starts or ():
        unknown = sorted(set(extra) - set(space.names))
        if unknown:
            raise ParameterError(f"extra start names {unknown[0]!r}, not a parameter of the space: {list(space.names)}")
        xs = np.array([float(extra.get(n, base_x[i])) for i, n in enumerate(space.names)])
        starts_u.append(space.to_unit(space.vector(dict(zip(space.names, xs)), what="extra start")))
    if starts > 1:
        from scipy.stats import qmc

        lhs = qmc.LatinHypercube(d=space.dim, rng=np.random.default_rng(seed)).random(starts - 1)
        starts_u += [np.asarray(r) for r in lhs]
    opts: list[Any] = []
    for k, u in enumerate(starts_u):
        if method == "nelder-mead":
            opts.append(NelderMead(u, step=step, xatol=xatol, fatol=fatol, max_evals=int(max_evals)))
        else:
            opts.append(
                CMAES(
                    u,
                    sigma0=sigma0,
                    popsize=popsize,
                    seed=int(seed) * 1000 + k + 1,
                    max_evals=int(max_evals),
                    xatol=xatol,
                    fatol=fatol,
                )
            )
    settings = {
        "method": method,
        "metric": metric,
        "direction": direction,
        "space": space.to_dict(),
        "starts": [list(map(float, u)) for u in starts_u],
        "seed": seed,
        "max_evals": int(max_evals),
        "step": step,
        "xatol": xatol,
        "fatol": fatol,
        "sigma0": sigma0,
        "popsize": popsize,
        "fixed": fixed,
    }
    jr = _Journal(Path(journal), settings) if journal is not None else None
    rows: list[dict[str, Any]] = []
    best_obj = math.inf
    t0 = time.perf_counter()
    rnd = 0
    replayed = 0
    while True:
        batch_u: list[np.ndarray] = []
        owners: list[tuple[int, int]] = []  # (start, n points)
        kinds: list[str] = []
        for k, opt in enumerate(opts):
            if opt.done:
                continue
            if method == "nelder-mead":
                kind = opt.next_kind
                u = opt.ask()
                if u is None:
                    continue
                batch_u.append(u[None, :])
                owners.append((k, 1))
                kinds.append(kind)
            else:
                U = opt.ask()
                if U is None:
                    continue
                batch_u.append(U)
                owners.append((k, U.shape[0]))
                kinds += [f"generation {opt.es.countiter}"] * U.shape[0]
        if not batch_u:
            break
        rnd += 1
        U = np.vstack(batch_u)
        X = space.from_unit(U)
        rec = jr.replay(U) if jr is not None else None
        if rec is not None:
            values = np.asarray([np.nan if v is None else v for v in rec["values"]], float)
            ok = np.asarray(rec["status"]) == "success"
            msgs = list(rec["message"])
            reasons = _journal_reasons(rec, ok)
            replayed += len(values)
        else:
            points = {n: X[:, i].copy() for i, n in enumerate(space.names)}
            for n, v in fixed.items():
                points[n] = np.full(X.shape[0], float(v))
            try:
                batch = as_batch_result(evaluate(points), X.shape[0])
            except ValueError as exc:
                raise ParameterError(str(exc)) from exc
            if metric not in batch.metrics:
                raise ParameterError(
                    f"metric {metric!r} is not among the evaluator's metrics: {', '.join(sorted(batch.metrics))}"
                )
            values = np.asarray(batch.metrics[metric], float).reshape(-1)
            reasons = batch.reason.copy()
            reasons[(reasons == Reason.SUCCESS) & ~np.isfinite(values)] = Reason.NON_FINITE
            ok = reasons == Reason.SUCCESS
            msgs = [
                "" if good else (str(s) or Reason.NON_FINITE.describe(f"non-finite {metric}"))
                for s, good in zip(batch.message, ok)
            ]
            if jr is not None:
                jr.append(
                    {
                        "round": rnd,
                        "points": U,
                        "values": values,
                        "status": ["success" if g else "failed" for g in ok],
                        "reason": [Reason(int(r)).label for r in reasons],
                        "message": msgs,
                    }
                )
        obj = np.where(ok, sign * values, np.inf)
        pos = 0
        for k, cnt in owners:
            if method == "nelder-mead":
                opts[k].tell(obj[pos])
            else:
                opts[k].tell(obj[pos : pos + cnt])
            for j in range(pos, pos + cnt):
                best_obj = min(best_obj, obj[j])
                rows.append(
                    {
                        "eval": len(rows) + 1,
                        "round": rnd,
                        "start": k,
                        "kind": kinds[j],
                        **{n: float(X[j, i]) for i, n in enumerate(space.names)},
                        "value": float(values[j]) if ok[j] else math.nan,
                        "objective": float(obj[j]),
                        "status": "success" if ok[j] else "failed",
                        "reason": Reason(int(reasons[j])).label,
                        "message": msgs[j],
                        "best_so_far": sign * best_obj if math.isfinite(best_obj) else math.nan,
                    }
                )
            pos += cnt
        if progress is not None:
            progress(
                {"round": rnd, "evals": len(rows), "best": sign * best_obj if math.isfinite(best_obj) else math.nan}
            )
    import pandas as pd

    hist = pd.DataFrame(rows, columns=_history_columns(space))
    per_start = []
    best_k, best_val = 0, math.inf
    for k, opt in enumerate(opts):
        h = hist[(hist["start"] == k) & (hist["status"] == "success")]
        if len(h):
            i = int(np.argmin(h["objective"].to_numpy()))
            xk = {n: float(h[n].iloc[i]) for n in space.names}
            vk = float(h["value"].iloc[i])
            ok_obj = float(h["objective"].iloc[i])
        else:
            xk, vk, ok_obj = {}, math.nan, math.inf
        per_start.append(
            {
                "start": k,
                "x0": space.as_dict(space.from_unit(starts_u[k])),
                "x": xk,
                "value": vk,
                "n_evals": int(opt.n_evals),
                "stop_reason": opt.stop_reason,
                "converged": bool(opt.converged),
            }
        )
        if ok_obj < best_val:
            best_k, best_val = k, ok_obj
    if not math.isfinite(best_val):
        causes = hist["reason"].value_counts().to_dict() if len(hist) else {}
        raise ParameterError(
            f"every evaluation failed ({len(rows)}: {', '.join(f'{k} {v}' for k, v in causes.items()) or '-'}); "
            f"first reason: {rows[0]['message'] if rows else '-'}"
        )
    b = per_start[best_k]
    return OptimizationResult(
        x=b["x"],
        value=b["value"],
        metric=metric,
        direction=direction,
        method=method,
        n_evals=len(rows),
        converged=b["converged"],
        stop_reason=b["stop_reason"],
        starts=per_start,
        history=hist,
        space=space,
        info={**settings, "wall_s": time.perf_counter() - t0, "replayed_evals": replayed, "rounds": rnd},
    )


def _history_columns(space: Space) -> list[str]:
    return [
        "eval",
        "round",
        "start",
        "kind",
        *space.names,
        "value",
        "objective",
        "status",
        "reason",
        "message",
        "best_so_far",
    ]


def _journal_reasons(rec: Mapping[str, Any], ok: np.ndarray) -> np.ndarray:
    """Reason codes of a journal round; a round written before reasons were recorded: model_error."""
    if "reason" in rec:
        return np.asarray([int(Reason.parse(r)) for r in rec["reason"]], np.int16)
    return np.where(ok, Reason.SUCCESS, Reason.MODEL_ERROR).astype(np.int16)
