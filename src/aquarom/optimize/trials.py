"""A durable SQLite store for hardware-in-the-loop optimisation (ask, run, tell).

A *study* optimises one measured objective (e.g. the net forward displacement
in 20 s) over bounded parameters with Nelder–Mead, one physical trial at a
time, possibly over days and from several terminals::

    store = TrialStore.create("pool.db", space, objective="forward_displacement_m", direction="max")
    a = store.ask()            # the next gait to run (idempotent while it is open)
    ...run it in the pool, measure...
    store.tell(0.41, ask_id=a.id, notes="battery 11.8 V")

Tables: ``meta`` (format, version), ``study`` (one row: parameter names, bounds,
units, objective, direction, algorithm and its settings), ``asks`` (id, kind,
parameters in SI and in the unit box, status ``open``/``told``, time) and
``tells`` (ask id, value, status ``success``/``failed``, the outcome's
:class:`~aquarom.results.Reason` label, extra metrics, notes, time). A store made
before the ``reason`` column existed gets it when opened (its earlier failed trials
read as ``model_error``; the change is additive, so older aquarom still reads the file).

Guarantees:

* every change is one transaction (``BEGIN IMMEDIATE``) in WAL mode with
  ``synchronous=FULL``: a crash or ``kill -9`` at any moment loses no told
  trial and never leaves a half-written one;
* concurrent writers are serialised by SQLite's lock (busy timeout 30 s): two
  processes telling the same ask at once give one success and one clear error;
* the Nelder–Mead state is never stored: it is *derived* by replaying the told
  history in order (deterministic), so it can never be out of sync with it; a
  history that the algorithm would not have produced is refused;
* ``ask`` while a trial is open returns that same open trial; ``tell`` for an
  unknown ask, or a second ``tell`` of the same ask, is a clear
  :class:`~aquarom.errors.StoreError`.

A failed trial (``failed=True``: the robot hit the wall, a motor stalled) is
recorded with its cause (``reason=``, a :class:`~aquarom.results.Reason`; default
``model_error``) and counts as the worst possible value, so the simplex moves away.
"""

from __future__ import annotations

import json
import math
import sqlite3
import time
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..dataio import atomic_path
from ..errors import ParameterError, StoreError
from ..jsonutil import to_jsonable
from ..results import Reason
from .driver import plot_convergence
from .nelder_mead import NelderMead
from .space import Space

__all__ = ["TrialStore", "Ask", "Tell"]

FORMAT = "aquarom-trial-store"
VERSION = 1

_SCHEMA = """
CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE study (
    id INTEGER PRIMARY KEY CHECK (id = 1),
    name TEXT NOT NULL,
    created TEXT NOT NULL,
    algorithm TEXT NOT NULL,
    objective TEXT NOT NULL,
    objective_unit TEXT NOT NULL,
    direction TEXT NOT NULL CHECK (direction IN ('max', 'min')),
    space_json TEXT NOT NULL,
    settings_json TEXT NOT NULL,
    metadata_json TEXT NOT NULL
);
CREATE TABLE asks (
    id INTEGER PRIMARY KEY,
    kind TEXT NOT NULL,
    params_json TEXT NOT NULL,
    unit_json TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('open', 'told')),
    created TEXT NOT NULL
);
CREATE TABLE tells (
    ask_id INTEGER PRIMARY KEY REFERENCES asks (id),
    value REAL,
    status TEXT NOT NULL CHECK (status IN ('success', 'failed')),
    metrics_json TEXT NOT NULL,
    notes TEXT NOT NULL,
    told TEXT NOT NULL,
    reason TEXT
);
CREATE UNIQUE INDEX one_open_ask ON asks (status) WHERE status = 'open';
"""


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


@dataclass(frozen=True)
class Ask:
    """A trial to run: ``id``, ``params`` (SI, ``{name: value}``), ``kind`` of Nelder–Mead step, ``created``."""

    id: int
    params: dict[str, float]
    unit: tuple[float, ...]
    kind: str
    status: str
    created: str
    reused: bool = False

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return {
            "id": self.id,
            "params": self.params,
            "kind": self.kind,
            "status": self.status,
            "created": self.created,
            "reused": self.reused,
        }


@dataclass(frozen=True)
class Tell:
    """A recorded measurement of an ask; ``reason``: the outcome's :class:`~aquarom.results.Reason` label."""

    ask_id: int
    value: float | None
    status: str
    metrics: dict[str, float]
    notes: str
    told: str
    reason: str = Reason.SUCCESS.label

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields."""
        return to_jsonable(self.__dict__)


class TrialStore:
    """A hardware-in-the-loop study in an SQLite file (see the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise StoreError(
                f"{self.path}: no such trial store; create it with 'aquarom swimmer trial new --store {self.path}'"
            )
        try:
            self._conn = self._connect(self.path)
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{self.path} is not an aquarom trial store ({exc})") from exc
        try:
            meta = dict(self._conn.execute("SELECT key, value FROM meta").fetchall())
        except sqlite3.DatabaseError as exc:
            self._conn.close()
            raise StoreError(f"{self.path} is not an aquarom trial store ({exc})") from exc
        if meta.get("format") != FORMAT:
            self._conn.close()
            raise StoreError(f"{self.path} is not an aquarom trial store")
        if int(meta.get("version", 0)) > VERSION:
            self._conn.close()
            raise StoreError(f"{self.path} was written by a newer aquarom (store version {meta['version']})")
        row = self._conn.execute(
            "SELECT name, created, algorithm, objective, objective_unit, direction, space_json, settings_json, metadata_json FROM study"
        ).fetchone()
        if row is None:
            raise StoreError(f"{self.path}: the study row is missing")
        self.name, self.created, self.algorithm, self.objective, self.objective_unit, self.direction = row[:6]
        self.space = Space.from_dict(json.loads(row[6]))
        self.settings: dict[str, Any] = json.loads(row[7])
        self.metadata: dict[str, Any] = json.loads(row[8])
        self._add_reason_column()

    def _add_reason_column(self) -> None:
        """Give a store made before outcome reasons were recorded its (nullable) ``reason`` column."""
        cols = {r[1] for r in self._conn.execute("PRAGMA table_info(tells)").fetchall()}
        if "reason" in cols:
            return
        with self._tx() as c:
            if "reason" not in {r[1] for r in c.execute("PRAGMA table_info(tells)").fetchall()}:
                c.execute("ALTER TABLE tells ADD COLUMN reason TEXT")

    @staticmethod
    def _connect(path: Path) -> sqlite3.Connection:
        conn = sqlite3.connect(str(path), timeout=30.0, isolation_level=None)
        conn.execute("PRAGMA busy_timeout = 30000")
        conn.execute("PRAGMA journal_mode = WAL")
        conn.execute("PRAGMA synchronous = FULL")
        conn.execute("PRAGMA foreign_keys = ON")
        return conn

    def close(self) -> None:
        """Close the database connection."""
        self._conn.close()

    def __enter__(self) -> TrialStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @contextmanager
    def _tx(self) -> Iterator[sqlite3.Connection]:
        """One write transaction: ``BEGIN IMMEDIATE`` ... ``COMMIT`` (rollback on any error)."""
        c = self._conn
        c.execute("BEGIN IMMEDIATE")
        try:
            yield c
        except BaseException:
            c.execute("ROLLBACK")
            raise
        else:
            c.execute("COMMIT")

    # -- creation ------------------------------------------------------------------------
    @classmethod
    def create(
        cls,
        path: str | Path,
        space: Space,
        *,
        objective: str,
        objective_unit: str = "-",
        direction: str = "max",
        x0: Mapping[str, float] | Sequence[float] | None = None,
        step: float = 0.25,
        xatol: float = 0.02,
        fatol: float = 0.0,
        max_trials: int = 60,
        name: str = "",
        metadata: Mapping[str, Any] | None = None,
        overwrite: bool = False,
    ) -> TrialStore:
        """Create a new study file.

        Parameters
        ----------
        space: the parameters and bounds (SI).
        objective: name of the measured quantity (e.g. ``forward_displacement_m``).
        objective_unit: its unit.
        direction: ``"max"`` or ``"min"``.
        x0: first trial (SI), default the centre of the box.
        step: initial simplex edge as a fraction of each range.
        xatol: stop when every vertex is within this of the best (fraction of each range).
        fatol: ... and every vertex's value within this of the best (objective unit).
        max_trials: stop after this many told trials.
        metadata: free JSON-friendly description (robot, model, pool, ...).
        """
        path = Path(path)
        if direction not in ("max", "min"):
            raise ParameterError(f"direction = {direction!r} must be 'max' or 'min'")
        if not objective:
            raise ParameterError("the study needs an objective name")
        if max_trials < space.dim + 1:
            raise ParameterError(f"max_trials = {max_trials} must be >= {space.dim + 1} (one simplex)")
        u0 = space.to_unit(space.vector(x0) if x0 is not None else space.centre())
        NelderMead(u0, step=step, xatol=xatol, fatol=fatol, max_evals=max_trials)  # validates the settings
        if path.exists():
            if not overwrite:
                raise StoreError(
                    f"{path} already exists; choose another file, or replace it (--overwrite; in Python overwrite=True)"
                )
            for suffix in ("", "-wal", "-shm"):
                Path(str(path) + suffix).unlink(missing_ok=True)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".creating")
        for suffix in ("", "-wal", "-shm"):
            Path(str(tmp) + suffix).unlink(missing_ok=True)
        conn = sqlite3.connect(str(tmp), isolation_level=None)
        try:
            conn.execute("BEGIN")
            for stmt in _SCHEMA.strip().split(";"):
                if stmt.strip():
                    conn.execute(stmt)
            conn.execute("INSERT INTO meta VALUES ('format', ?), ('version', ?)", (FORMAT, str(VERSION)))
            settings = {
                "x0_unit": [float(v) for v in u0],
                "step": float(step),
                "xatol": float(xatol),
                "fatol": float(fatol),
                "max_trials": int(max_trials),
                "bounds_handling": "projection onto the unit box (clipping)",
            }
            conn.execute(
                "INSERT INTO study VALUES (1, ?, ?, 'nelder-mead', ?, ?, ?, ?, ?, ?)",
                (
                    name or path.stem,
                    _now(),
                    objective,
                    objective_unit,
                    direction,
                    json.dumps(space.to_dict()),
                    json.dumps(settings),
                    json.dumps(to_jsonable(dict(metadata or {}))),
                ),
            )
            conn.execute("COMMIT")
        except BaseException:
            conn.close()
            Path(tmp).unlink(missing_ok=True)
            raise
        conn.close()
        tmp.replace(path)  # the study appears complete or not at all
        return cls(path)

    # -- the optimiser, derived from the history ------------------------------------------
    def _told(self, conn: sqlite3.Connection | None = None) -> list[tuple[int, list[float], float | None, str]]:
        c = conn or self._conn
        return [
            (r[0], json.loads(r[1]), r[2], r[3])
            for r in c.execute(
                "SELECT a.id, a.unit_json, t.value, t.status FROM asks a JOIN tells t ON t.ask_id = a.id ORDER BY a.id"
            ).fetchall()
        ]

    def _objective(self, value: float | None, status: str) -> float:
        if status != "success" or value is None or not math.isfinite(value):
            return math.inf
        return -value if self.direction == "max" else value

    def optimizer(self, conn: sqlite3.Connection | None = None) -> NelderMead:
        """The Nelder–Mead state, rebuilt by replaying the told trials in order."""
        s = self.settings
        told = self._told(conn)
        return NelderMead.replay(
            [(u, self._objective(v, st)) for _, u, v, st in told],
            x0=np.asarray(s["x0_unit"], float),
            step=s["step"],
            xatol=s["xatol"],
            fatol=s["fatol"],
            max_evals=s["max_trials"],
        )

    # -- ask / tell --------------------------------------------------------------------------
    def _row_to_ask(self, r: Sequence[Any], reused: bool = False) -> Ask:
        return Ask(int(r[0]), json.loads(r[2]), tuple(json.loads(r[3])), r[1], r[4], r[5], reused)

    def open_ask(self) -> Ask | None:
        """The asked trial not told yet, if any."""
        r = self._conn.execute(
            "SELECT id, kind, params_json, unit_json, status, created FROM asks WHERE status = 'open'"
        ).fetchone()
        return self._row_to_ask(r, True) if r else None

    def ask(self) -> Ask | None:
        """The trial to run next; the open one if there is one. ``None`` when the study is finished."""
        with self._tx() as c:
            r = c.execute(
                "SELECT id, kind, params_json, unit_json, status, created FROM asks WHERE status = 'open'"
            ).fetchone()
            if r:
                return self._row_to_ask(r, True)
            nm = self.optimizer(c)
            kind = nm.next_kind
            u = nm.ask()
            if u is None or kind is None:
                return None
            x = self.space.from_unit(u)
            params = self.space.as_dict(x)
            (next_id,) = c.execute("SELECT COALESCE(MAX(id), 0) + 1 FROM asks").fetchone()
            created = _now()
            c.execute(
                "INSERT INTO asks (id, kind, params_json, unit_json, status, created) VALUES (?, ?, ?, ?, 'open', ?)",
                (next_id, kind, json.dumps(params), json.dumps([float(v) for v in u]), created),
            )
            return Ask(int(next_id), params, tuple(float(v) for v in u), kind, "open", created, False)

    def tell(
        self,
        value: float | None = None,
        *,
        ask_id: int | None = None,
        failed: bool = False,
        metrics: Mapping[str, float] | None = None,
        notes: str = "",
        reason: Reason | str | None = None,
    ) -> Tell:
        """Record the measurement of an ask (default: the open one).

        ``value`` is the objective as measured (not negated). ``failed=True``
        records a trial that could not be measured (counted as the worst value), with its
        cause ``reason`` (a :class:`~aquarom.results.Reason` or its label, default
        ``model_error``; a simulated trial passes its run's reason). ``reason`` implies a failure
        unless it is ``success``.
        """
        why = Reason.parse(reason) if reason is not None else None
        if why is not None and why is not Reason.SUCCESS:
            failed = True
        if failed and why is Reason.SUCCESS:
            raise ParameterError("a failed trial cannot have reason 'success'")
        outcome = (why or Reason.MODEL_ERROR) if failed else Reason.SUCCESS
        if not failed:
            if value is None:
                raise ParameterError(f"tell needs the measured {self.objective} (or failed=True)")
            value = float(value)
            if not math.isfinite(value):
                raise ParameterError(
                    f"measured {self.objective} = {value} is not a finite number; tell it as failed instead"
                )
        with self._tx() as c:
            if ask_id is None:
                r = c.execute("SELECT id FROM asks WHERE status = 'open'").fetchone()
                if r is None:
                    n = c.execute("SELECT COUNT(*) FROM asks").fetchone()[0]
                    raise StoreError(
                        f"{self.path}: no open ask to tell ({n} trial(s) asked, all told); run 'ask' first"
                    )
                ask_id = int(r[0])
            r = c.execute("SELECT id, status FROM asks WHERE id = ?", (int(ask_id),)).fetchone()
            if r is None:
                ids = [x[0] for x in c.execute("SELECT id FROM asks WHERE status = 'open'").fetchall()]
                hi = c.execute("SELECT MAX(id) FROM asks").fetchone()[0]
                raise StoreError(
                    f"{self.path}: tell for ask #{ask_id} matches no ask (asks are #1..#{hi or 0}; "
                    f"open: {', '.join('#' + str(i) for i in ids) or 'none'})"
                )
            if r[1] == "told":
                prev = c.execute("SELECT value, status, told FROM tells WHERE ask_id = ?", (int(ask_id),)).fetchone()
                raise StoreError(
                    f"{self.path}: ask #{ask_id} was already told ({prev[1]}, {self.objective} = {prev[0]} at {prev[2]}); "
                    "a trial is told once"
                )
            told = _now()
            status = "failed" if failed else "success"
            c.execute(
                "INSERT INTO tells (ask_id, value, status, metrics_json, notes, told, reason) VALUES (?, ?, ?, ?, ?, ?, ?)",
                (
                    int(ask_id),
                    None if failed else value,
                    status,
                    json.dumps(to_jsonable(dict(metrics or {}))),
                    notes,
                    told,
                    outcome.label,
                ),
            )
            c.execute("UPDATE asks SET status = 'told' WHERE id = ?", (int(ask_id),))
        return Tell(int(ask_id), None if failed else value, status, dict(metrics or {}), notes, told, outcome.label)

    # -- reports ------------------------------------------------------------------------------
    def history(self) -> Any:
        """Every ask and its tell, a :class:`pandas.DataFrame` (one row per trial, in order).

        Columns: ``trial, kind, <parameters>, value, status, reason, best_so_far, ask_status, asked,
        told, notes`` and ``metric_<name>`` for extra measured quantities; ``reason`` is the outcome's
        :class:`~aquarom.results.Reason` label (``""`` while the trial is open).
        """
        import pandas as pd

        rows = []
        best = math.inf
        for r in self._conn.execute(
            "SELECT a.id, a.kind, a.params_json, a.status, a.created, t.value, t.status, t.metrics_json, t.notes, t.told, "
            "t.reason FROM asks a LEFT JOIN tells t ON t.ask_id = a.id ORDER BY a.id"
        ).fetchall():
            params = json.loads(r[2])
            row = {"trial": int(r[0]), "kind": r[1], **params, "ask_status": r[3], "asked": r[4]}
            if r[3] == "told":
                obj = self._objective(r[5], r[6])
                best = min(best, obj)
                row.update(
                    {
                        "value": r[5] if r[5] is not None else math.nan,
                        "status": r[6],
                        "reason": r[10] or (Reason.SUCCESS.label if r[6] == "success" else Reason.MODEL_ERROR.label),
                        "best_so_far": (-best if self.direction == "max" else best)
                        if math.isfinite(best)
                        else math.nan,
                        "notes": r[8],
                        "told": r[9],
                    }
                )
                for k, v in json.loads(r[7]).items():
                    row[f"metric_{k}"] = v
            else:
                row.update(
                    {
                        "value": math.nan,
                        "status": "open",
                        "reason": "",
                        "best_so_far": math.nan,
                        "notes": "",
                        "told": "",
                    }
                )
            rows.append(row)
        cols = [
            "trial",
            "kind",
            *self.space.names,
            "value",
            "status",
            "reason",
            "best_so_far",
            "ask_status",
            "asked",
            "told",
            "notes",
        ]
        df = pd.DataFrame(rows)
        if df.empty:
            return pd.DataFrame(columns=cols)
        extra = [c for c in df.columns if c not in cols]
        return df[cols + extra]

    def status(self) -> dict[str, Any]:
        """Where the study stands: counts, the best trial, the simplex, convergence."""
        nm = self.optimizer()
        h = self.history()
        told = h[h["ask_status"] == "told"] if len(h) else h
        ok = told[told["status"] == "success"] if len(told) else told
        best = None
        if len(ok):
            vals = ok["value"].to_numpy(float)
            i = int(np.argmax(vals) if self.direction == "max" else np.argmin(vals))
            rb = ok.iloc[i]
            best = {
                "trial": int(rb["trial"]),
                "params": {n: float(rb[n]) for n in self.space.names},
                "value": float(rb["value"]),
            }
        sim, fsim = nm.simplex()
        simplex = []
        for u, f in zip(sim, fsim):
            simplex.append(
                {
                    "params": self.space.as_dict(self.space.from_unit(u)),
                    "value": (None if not math.isfinite(f) else (-f if self.direction == "max" else f)),
                }
            )
        oa = self.open_ask()
        size = float(np.max(np.abs(sim[1:] - sim[0]))) if len(sim) > 1 else math.nan
        return to_jsonable(
            {
                "store": str(self.path),
                "study": self.name,
                "objective": self.objective,
                "objective_unit": self.objective_unit,
                "direction": self.direction,
                "algorithm": self.algorithm,
                "parameters": self.space.to_dict(),
                "settings": self.settings,
                "trials_told": int(len(told)),
                "trials_failed": int((told["status"] == "failed").sum()) if len(told) else 0,
                "failures": _failure_counts(told),
                "open_ask": oa.to_dict() if oa else None,
                "best": best,
                "simplex": simplex,
                "simplex_size_unit": size,
                "iterations": nm.iterations,
                "finished": nm.done,
                "stop_reason": nm.stop_reason,
                "next_kind": nm.next_kind,
                "metadata": self.metadata,
            }
        )

    def export_csv(self, path: str | Path) -> Path:
        """Write the history as CSV (atomically)."""
        path = Path(path)
        df = self.history()
        header = f"# aquarom trial store {self.path.name}: study {self.name!r}, objective {self.objective} [{self.objective_unit}] ({self.direction}), parameters in SI\n"
        with atomic_path(path) as tmp, open(tmp, "w") as fh:
            fh.write(header)
            df.to_csv(fh, index=False)
        return path

    def plot_convergence(self, ax: Any = None, title: str | None = None) -> Any:
        """Measured value per trial and the best so far; returns the Axes."""
        h = self.history()
        h = h[h["ask_status"] == "told"].copy()
        h["eval"] = h["trial"]
        h["start"] = 0
        return plot_convergence(
            h, metric=self.objective, direction=self.direction, ax=ax, title=title or f"trial store {self.path.name}"
        )


def _failure_counts(told: Any) -> dict[str, int]:
    """Failed told trials counted by cause, most frequent first."""
    if not len(told):
        return {}
    bad = told.loc[told["status"] == "failed", "reason"].value_counts()
    return {str(k): int(v) for k, v in bad.items()}
