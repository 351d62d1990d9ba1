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
parameters in SI and in the unit box, status ``open``/``told``/``withdrawn``, time),
``tells`` (ask id, value, status ``success``/``failed``, the outcome's
:class:`~aquarom.results.Reason` label, extra metrics, notes, time, ``forced``) and
``corrections`` (every ``amend``/``retract``/``withdraw``, with its value, reason and time;
nothing is ever deleted or overwritten).

Identity: ``PRAGMA application_id`` = :data:`APPLICATION_ID` (``AQTS``) and ``PRAGMA
user_version`` = :data:`VERSION`, set on creation. Opening a path first opens it read-only
(``file:...?mode=ro``) and checks the SQLite header (and the file size against the header's page
count), the application id, the tables, ``quick_check`` and the version; only then is it opened
read-write (WAL). An empty, truncated or damaged file, a non-SQLite file, another program's SQLite
database or a newer store is a :class:`~aquarom.errors.ForeignFileError` with the file untouched.
A version-1 store (written before stores had an application id, recognised by its ``meta`` table;
one made before the ``reason`` column too) is migrated on its first open, in one transaction.

Corrections: :meth:`TrialStore.amend` and :meth:`TrialStore.retract` (CLI ``trial amend``,
``trial retract``; ``trial history`` lists :meth:`TrialStore.log`). Queries use the latest
non-retracted value, and the Nelder-Mead state is replayed from the corrected history
(:meth:`TrialStore._replay`). A told value must be finite and inside
:meth:`TrialStore.plausible_range` (ten spreads of the earlier trials) unless ``force``.

Guarantees:

* every change is one transaction (``BEGIN IMMEDIATE``) in WAL mode with
  ``synchronous=FULL``: a crash or ``kill -9`` at any moment loses no told
  trial and never leaves a half-written one;
* concurrent writers are serialised by SQLite's lock (busy timeout 30 s): two
  processes telling the same ask at once give one success and one clear error;
* the Nelder–Mead state is never stored: it is *derived* by replaying the (corrected) told
  history in order (deterministic), so it can never be out of sync with it; a
  history that the algorithm would not have produced (before any correction) is refused;
* ``ask`` while a trial is open returns that same open trial; ``tell`` for an
  unknown or withdrawn ask, or a second ``tell`` of the same ask, is a clear
  :class:`~aquarom.errors.StoreError` (a told value is corrected with ``amend``).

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
from urllib.parse import quote

import numpy as np

from ..dataio import atomic_path, describe_file
from ..errors import ForeignFileError, ParameterError, StoreError
from ..jsonutil import to_jsonable
from ..results import Reason
from .driver import plot_convergence
from .nelder_mead import NelderMead
from .space import Space

__all__ = ["TrialStore", "Ask", "Tell"]

FORMAT = "aquarom-trial-store"
#: the schema version, also in ``PRAGMA user_version`` (1: before corrections; 2: corrections, withdrawn asks)
VERSION = 2
#: ``PRAGMA application_id`` of every trial store: the bytes ``AQTS`` (aquarom trial store)
APPLICATION_ID = 0x41515453
#: a told value is plausible within this many spreads of the earlier values (see :meth:`TrialStore.plausible_range`)
PLAUSIBLE_FACTOR = 10.0
#: ... and within this many while fewer than :data:`PLAUSIBLE_MIN_TRIALS` earlier values exist: the first
#: trials of a search are often near zero (a poor start), and a good gait then moves tens of times further
PLAUSIBLE_FACTOR_FEW = 100.0
#: earlier successful trials needed before :data:`PLAUSIBLE_FACTOR` applies
PLAUSIBLE_MIN_TRIALS = 3
#: with no earlier value to compare with, a told value is plausible within +-this (objective unit)
PLAUSIBLE_ABS = 1e6
_SQLITE_MAGIC = b"SQLite format 3\x00"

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
    status TEXT NOT NULL CHECK (status IN ('open', 'told', 'withdrawn')),
    created TEXT NOT NULL
);
CREATE TABLE tells (
    ask_id INTEGER PRIMARY KEY REFERENCES asks (id),
    value REAL,
    status TEXT NOT NULL CHECK (status IN ('success', 'failed')),
    metrics_json TEXT NOT NULL,
    notes TEXT NOT NULL,
    told TEXT NOT NULL,
    reason TEXT,
    forced INTEGER NOT NULL DEFAULT 0
);
CREATE UNIQUE INDEX one_open_ask ON asks (status) WHERE status = 'open';
CREATE TABLE corrections (
    id INTEGER PRIMARY KEY,
    ask_id INTEGER NOT NULL REFERENCES asks (id),
    action TEXT NOT NULL CHECK (action IN ('amend', 'retract', 'withdraw')),
    value REAL,
    status TEXT,
    outcome TEXT,
    forced INTEGER NOT NULL DEFAULT 0,
    why TEXT NOT NULL,
    made TEXT NOT NULL
);
"""

#: version 1 -> 2: asks may be 'withdrawn' (rebuilt: SQLite cannot change a CHECK), tells get 'forced',
#: the corrections table appears. Run with foreign keys off, in one transaction.
_MIGRATE_1_2 = """
CREATE TABLE asks_v2 (
    id INTEGER PRIMARY KEY,
    kind TEXT NOT NULL,
    params_json TEXT NOT NULL,
    unit_json TEXT NOT NULL,
    status TEXT NOT NULL CHECK (status IN ('open', 'told', 'withdrawn')),
    created TEXT NOT NULL
);
INSERT INTO asks_v2 (id, kind, params_json, unit_json, status, created)
    SELECT id, kind, params_json, unit_json, status, created FROM asks;
DROP TABLE asks;
ALTER TABLE asks_v2 RENAME TO asks;
CREATE UNIQUE INDEX one_open_ask ON asks (status) WHERE status = 'open';
ALTER TABLE tells ADD COLUMN forced INTEGER NOT NULL DEFAULT 0;
CREATE TABLE corrections (
    id INTEGER PRIMARY KEY,
    ask_id INTEGER NOT NULL REFERENCES asks (id),
    action TEXT NOT NULL CHECK (action IN ('amend', 'retract', 'withdraw')),
    value REAL,
    status TEXT,
    outcome TEXT,
    forced INTEGER NOT NULL DEFAULT 0,
    why TEXT NOT NULL,
    made TEXT NOT NULL
);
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


@dataclass(frozen=True)
class _Trial:
    """One ask as the store sees it now: its latest told value (after amendments), or retracted."""

    id: int
    unit: list[float]
    ask_status: str
    value: float | None
    status: str | None
    outcome: str | None
    forced: bool
    retracted: bool
    corrections: int


def _truncated(path: Path, size: int, expected: int | None) -> ForeignFileError:
    of = f" ({size:,} of {expected:,} bytes)" if expected else f" ({size:,} bytes)"
    return ForeignFileError(
        f"{path} is a truncated SQLite database{of}, not a usable aquarom trial store; "
        "restore it from a backup or copy it again (nothing was written to it)"
    )


def _identify(path: Path) -> int:
    """Check, reading only, that ``path`` is an aquarom trial store; return its schema version.

    Refused (:class:`~aquarom.errors.ForeignFileError`, the file untouched): a directory, an empty or
    truncated file, a file that is not SQLite, another program's SQLite database (another
    ``application_id``, or none and no aquarom ``meta`` table), a damaged database, a newer schema.
    A store made before stores had an ``application_id`` (version 1) is recognised by its ``meta``
    table and tables, and migrated by the read-write open that follows.
    """
    expected = "expected an aquarom trial store (an SQLite database made by 'aquarom swimmer trial new')"
    remedy = "check the --store path, or create a study with 'aquarom swimmer trial new'"
    if not path.exists():
        raise StoreError(f"{path}: no such trial store; create it with 'aquarom swimmer trial new --store {path}'")
    if path.is_dir():
        raise ForeignFileError(f"{path} is a directory, not an aquarom trial store; {expected}")
    size = path.stat().st_size
    if size == 0:
        raise ForeignFileError(f"{path} is empty (0 bytes), not an aquarom trial store; {expected}; {remedy}")
    with open(path, "rb") as fh:
        head = fh.read(100)
    if not head.startswith(_SQLITE_MAGIC):
        raise ForeignFileError(f"{path} is {describe_file(path)}, not an aquarom trial store; {expected}; {remedy}")
    if len(head) < 100:
        raise _truncated(path, size, None)
    page_size = int.from_bytes(head[16:18], "big")
    page_size = 65536 if page_size == 1 else page_size
    n_pages = int.from_bytes(head[28:32], "big")
    if page_size < 512 or size % page_size:
        raise _truncated(path, size, None)
    if n_pages and head[24:28] == head[92:96] and size < page_size * n_pages:
        raise _truncated(path, size, page_size * n_pages)
    uri = "file:" + quote(str(path.resolve())) + "?mode=ro"
    try:
        conn = sqlite3.connect(uri, uri=True, timeout=30.0)
    except sqlite3.Error as exc:  # pragma: no cover - unreadable (permissions): say so
        raise ForeignFileError(f"{path}: cannot be opened read-only to check what it is ({exc})") from exc
    try:
        conn.execute("PRAGMA busy_timeout = 30000")
        app_id = int(conn.execute("PRAGMA application_id").fetchone()[0])
        user_version = int(conn.execute("PRAGMA user_version").fetchone()[0])
        tables = sorted(r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type = 'table'"))
        check = conn.execute("PRAGMA quick_check").fetchone()[0]
        meta: dict[str, str] = {}
        if "meta" in tables:
            try:
                meta = dict(conn.execute("SELECT key, value FROM meta").fetchall())
            except (sqlite3.DatabaseError, ValueError):
                meta = {}
    except sqlite3.DatabaseError as exc:
        raise ForeignFileError(
            f"{path} is a damaged SQLite database ({exc}), not a usable aquarom trial store; restore it from a backup"
        ) from exc
    finally:
        conn.close()
    listed = ", ".join(tables[:8]) + (", ..." if len(tables) > 8 else "") or "none"
    if app_id not in (0, APPLICATION_ID):
        raise ForeignFileError(
            f"{path} is the SQLite database of another program (application_id {app_id:#010x}, tables: {listed}), "
            f"not an aquarom trial store (application_id {APPLICATION_ID:#010x}); {remedy}"
        )
    if meta.get("format") != FORMAT or not {"meta", "study", "asks", "tells"} <= set(tables):
        raise ForeignFileError(
            f"{path} is an SQLite database (tables: {listed}) but not an aquarom trial store; {expected}; {remedy}"
        )
    try:
        version = user_version if app_id == APPLICATION_ID else int(meta.get("version", "0"))
    except ValueError:
        version = 0
    if version > VERSION:
        raise ForeignFileError(
            f"{path} was written by a newer aquarom (trial store version {version}; this aquarom reads up to "
            f"{VERSION}); upgrade aquarom to open it"
        )
    if version < 1:
        raise ForeignFileError(f"{path}: trial store version {meta.get('version')!r} is not valid; {expected}")
    if check != "ok":
        raise ForeignFileError(
            f"{path} is a damaged aquarom trial store (SQLite quick_check: {check}); restore it from a backup"
        )
    return version


class TrialStore:
    """A hardware-in-the-loop study in an SQLite file (see the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        version = _identify(self.path)  # read-only: a file that is not a store is refused untouched
        try:
            self._conn = self._connect(self.path)
            if version < VERSION:
                self._migrate()
            row = self._conn.execute(
                "SELECT name, created, algorithm, objective, objective_unit, direction, space_json, settings_json, "
                "metadata_json FROM study"
            ).fetchone()
        except sqlite3.DatabaseError as exc:
            raise StoreError(f"{self.path}: the trial store cannot be read ({exc})") from exc
        if row is None:
            self._conn.close()
            raise StoreError(f"{self.path}: the study row is missing")
        self.name, self.created, self.algorithm, self.objective, self.objective_unit, self.direction = row[:6]
        self.space = Space.from_dict(json.loads(row[6]))
        self.settings: dict[str, Any] = json.loads(row[7])
        self.metadata: dict[str, Any] = json.loads(row[8])

    def _migrate(self) -> None:
        """Bring a version-1 store to version 2 in one transaction (another process may have done it already)."""
        c = self._conn
        c.execute("PRAGMA foreign_keys = OFF")  # the asks table is rebuilt under the tells that refer to it
        try:
            with self._tx():
                if int(c.execute("PRAGMA user_version").fetchone()[0]) >= VERSION:
                    return
                if "reason" not in {r[1] for r in c.execute("PRAGMA table_info(tells)").fetchall()}:
                    c.execute("ALTER TABLE tells ADD COLUMN reason TEXT")
                for stmt in _MIGRATE_1_2.strip().split(";"):
                    if stmt.strip():
                        c.execute(stmt)
                c.execute("UPDATE meta SET value = ? WHERE key = 'version'", (str(VERSION),))
                c.execute(f"PRAGMA application_id = {APPLICATION_ID}")
                c.execute(f"PRAGMA user_version = {VERSION}")
                bad = c.execute("PRAGMA foreign_key_check").fetchall()
                if bad:  # pragma: no cover - a v1 store always has a tell's ask
                    raise StoreError(f"{self.path}: migration found tells without their ask: {bad[:3]}")
        finally:
            c.execute("PRAGMA foreign_keys = ON")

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
        x0: first trial [SI unit of each parameter], default the centre of the box.
        step: initial simplex edge as a fraction of each range [-].
        xatol: stop when every vertex is within this of the best (fraction of each range) [-].
        fatol: ... and every vertex's value within this of the best [objective unit].
        max_trials: stop after this many told trials [-].
        metadata: free JSON-friendly description (robot, model, pool, ...).
        overwrite: replace an existing trial store at ``path`` (a file that is not one is refused, kept).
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
            try:
                _identify(path)  # overwrite replaces a trial store, never another program's file
            except ForeignFileError as exc:
                raise ForeignFileError(
                    f"overwrite replaces only an aquarom trial store, so {path} is kept: {exc}; delete it yourself "
                    "if it is meant to go"
                ) from None
            for suffix in ("", "-wal", "-shm"):
                Path(str(path) + suffix).unlink(missing_ok=True)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".creating")
        for suffix in ("", "-wal", "-shm"):
            Path(str(tmp) + suffix).unlink(missing_ok=True)
        conn = sqlite3.connect(str(tmp), isolation_level=None)
        try:
            conn.execute("BEGIN")
            conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
            conn.execute(f"PRAGMA user_version = {VERSION}")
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

    # -- the optimiser, derived from the (corrected) history -------------------------------------
    def _trials(self, conn: sqlite3.Connection | None = None) -> list[_Trial]:
        """Every ask in order, with its latest told value (amendments applied) or retracted."""
        c = conn or self._conn
        latest: dict[int, tuple[Any, ...]] = {}
        count: dict[int, int] = {}
        for ask_id, action, value, status, outcome, forced in c.execute(
            "SELECT ask_id, action, value, status, outcome, forced FROM corrections ORDER BY id"
        ).fetchall():
            if action == "withdraw":
                continue
            latest[int(ask_id)] = (action, value, status, outcome, forced)
            count[int(ask_id)] = count.get(int(ask_id), 0) + 1
        out = []
        for r in c.execute(
            "SELECT a.id, a.unit_json, a.status, t.value, t.status, t.reason, t.forced "
            "FROM asks a LEFT JOIN tells t ON t.ask_id = a.id ORDER BY a.id"
        ).fetchall():
            i = int(r[0])
            value, status, outcome, forced, retracted = r[3], r[4], r[5], bool(r[6]), False
            if status is not None and not outcome:
                outcome = Reason.SUCCESS.label if status == "success" else Reason.MODEL_ERROR.label
            if i in latest:
                action, cv, cs, co, cf = latest[i]
                if action == "retract":
                    retracted = True
                else:
                    value, status, outcome, forced = cv, cs, co, bool(cf)
            out.append(_Trial(i, json.loads(r[1]), r[2], value, status, outcome, forced, retracted, count.get(i, 0)))
        return out

    def _objective(self, value: float | None, status: str | None) -> float:
        if status != "success" or value is None or not math.isfinite(value):
            return math.inf
        return -value if self.direction == "max" else value

    def _replay(self, conn: sqlite3.Connection | None = None) -> tuple[NelderMead, set[int], list[_Trial]]:
        """Replay the corrected history: the optimiser, the trials it used, and every trial.

        The told trials are replayed in order with their latest value (a retracted one is left
        out). Up to the first corrected trial each must be the point Nelder-Mead asks (else the
        history was edited: :class:`StoreError`); from there on, a trial that is not the point the
        corrected optimiser asks is *superseded*: skipped by the replay (it stays in the history and
        counts for the best trial), while the trials asked after the correction, which are, are
        replayed. So the next ask is the one a fresh store told only the replayed values would make.
        """
        s = self.settings
        trials = self._trials(conn)
        corrected = [t.id for t in trials if t.corrections]
        first = min(corrected) if corrected else None
        nm = NelderMead(
            np.asarray(s["x0_unit"], float),
            step=s["step"],
            xatol=s["xatol"],
            fatol=s["fatol"],
            max_evals=s["max_trials"],
        )
        used: set[int] = set()
        told = [t for t in trials if t.ask_status == "told"]
        for i, t in enumerate(told, 1):
            if t.retracted:
                continue
            want = nm.ask()
            fits = want is not None and np.allclose(np.asarray(t.unit, float), want, rtol=0, atol=1e-9)
            if not fits:
                if first is not None and t.id >= first:
                    continue  # superseded by a correction: not a point the corrected optimiser asks
                if want is None:
                    raise StoreError(
                        f"{self.path}: history entry {i} comes after the optimisation finished ({nm.stop_reason})"
                    )
                raise StoreError(
                    f"{self.path}: history entry {i} is at {np.round(np.asarray(t.unit, float), 6).tolist()} but "
                    f"Nelder-Mead asks {np.round(want, 6).tolist()} there: the history was made with other settings "
                    "or was edited"
                )
            nm.tell(self._objective(t.value, t.status))
            used.add(t.id)
        return nm, used, trials

    def optimizer(self, conn: sqlite3.Connection | None = None) -> NelderMead:
        """The Nelder–Mead state, rebuilt by replaying the corrected told history in order (see :meth:`_replay`)."""
        return self._replay(conn)[0]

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

    def plausible_range(
        self, *, exclude: int | None = None, conn: sqlite3.Connection | None = None
    ) -> tuple[float, float, str]:
        """The range of objective values taken as plausible for the next told value: ``(lo, hi, basis)``.

        The rule: with earlier successful trials (told, not retracted, not stored with ``force``;
        ``exclude``: leave out that trial number [-], the one being amended) spanning ``[vmin, vmax]``,
        ``w = max(vmax - vmin, |vmin|, |vmax|)`` and the range is
        ``[vmin - F w, vmax + F w]`` with ``F =`` :data:`PLAUSIBLE_FACTOR` (10) once there are
        :data:`PLAUSIBLE_MIN_TRIALS` (3) earlier values, :data:`PLAUSIBLE_FACTOR_FEW` (100) before: a value
        more than ten spreads (or ten magnitudes) from everything measured so far, such as a length in cm
        told as m (100x) or an overflow (``1e308``), is refused unless forced (before the third trial only
        the grosser errors are caught: a search's first trials are often near zero, and a good gait then
        moves tens of times further than a poor start). With no earlier value (or all zero),
        ``|value| <=`` :data:`PLAUSIBLE_ABS` (``1e6`` in the objective's unit). ``basis`` says which.
        """
        vals = [
            float(t.value)
            for t in self._trials(conn)
            if t.ask_status == "told"
            and not t.retracted
            and t.status == "success"
            and not t.forced
            and t.id != exclude
            and t.value is not None
            and math.isfinite(t.value)
        ]
        if vals:
            vmin, vmax = min(vals), max(vals)
            w = max(vmax - vmin, abs(vmin), abs(vmax))
            f = PLAUSIBLE_FACTOR if len(vals) >= PLAUSIBLE_MIN_TRIALS else PLAUSIBLE_FACTOR_FEW
            if w > 0:
                return (
                    vmin - f * w,
                    vmax + f * w,
                    f"{f:g} spreads around the {len(vals)} earlier successful trial(s), "
                    f"{vmin:.4g} .. {vmax:.4g} {self.objective_unit}",
                )
        return -PLAUSIBLE_ABS, PLAUSIBLE_ABS, "no earlier trial to compare with: |value| <= 1e6"

    def _check_value(self, value: float, *, force: bool, conn: sqlite3.Connection, exclude: int | None = None) -> None:
        if not math.isfinite(value):
            raise ParameterError(
                f"measured {self.objective} = {value} is not a finite number; tell it as failed instead"
            )
        if force:
            return
        lo, hi, basis = self.plausible_range(exclude=exclude, conn=conn)
        if not lo <= value <= hi:
            raise ParameterError(
                f"measured {self.objective} = {value:g} {self.objective_unit} is far outside the plausible range "
                f"[{lo:.4g}, {hi:.4g}] {self.objective_unit} ({basis}); check its unit (cm typed as m?), or pass "
                "--force (force=True) to store it, flagged"
            )

    def tell(
        self,
        value: float | None = None,
        *,
        ask_id: int | None = None,
        failed: bool = False,
        metrics: Mapping[str, float] | None = None,
        notes: str = "",
        reason: Reason | str | None = None,
        force: bool = False,
    ) -> Tell:
        """Record the measurement of an ask (default: the open one).

        ``value`` is the objective as measured (not negated) [objective unit]; it must be finite and, unless
        ``force=True`` (then it is stored flagged ``forced``), inside :meth:`plausible_range`.
        ``failed=True`` records a trial that could not be measured (counted as the worst value),
        with its cause ``reason`` (a :class:`~aquarom.results.Reason` or its label, default
        ``model_error``; a simulated trial passes its run's reason). ``reason`` implies a failure
        unless it is ``success``. A told value is corrected with :meth:`amend` or :meth:`retract`.
        ``ask_id`` is the trial number [-] of the ask measured; ``metrics`` are more measured quantities
        (``{name: value}`` [each in its own unit], stored alongside).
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
                    f"a trial is told once (correct it with 'trial amend {ask_id} VALUE --reason TEXT')"
                )
            if r[1] == "withdrawn":
                w = c.execute(
                    "SELECT why, made FROM corrections WHERE ask_id = ? AND action = 'withdraw' ORDER BY id DESC",
                    (int(ask_id),),
                ).fetchone()
                raise StoreError(
                    f"{self.path}: ask #{ask_id} was withdrawn ({w[0] if w else '-'}, at {w[1] if w else '-'}); "
                    "run 'ask' for the trial to run now"
                )
            if not failed:
                assert value is not None
                self._check_value(value, force=force, conn=c)
            told = _now()
            status = "failed" if failed else "success"
            c.execute(
                "INSERT INTO tells (ask_id, value, status, metrics_json, notes, told, reason, forced) "
                "VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                (
                    int(ask_id),
                    None if failed else value,
                    status,
                    json.dumps(to_jsonable(dict(metrics or {}))),
                    notes,
                    told,
                    outcome.label,
                    int(bool(force) and not failed),
                ),
            )
            c.execute("UPDATE asks SET status = 'told' WHERE id = ?", (int(ask_id),))
        return Tell(int(ask_id), None if failed else value, status, dict(metrics or {}), notes, told, outcome.label)

    # -- corrections (never deleting) ---------------------------------------------------------
    def _told_ask(self, c: sqlite3.Connection, ask_id: int, what: str) -> str:
        r = c.execute("SELECT status FROM asks WHERE id = ?", (int(ask_id),)).fetchone()
        if r is None:
            hi = c.execute("SELECT MAX(id) FROM asks").fetchone()[0]
            raise StoreError(f"{self.path}: {what} trial #{ask_id}: no such trial (trials are #1..#{hi or 0})")
        return str(r[0])

    def _withdraw_stale(self, c: sqlite3.Connection, why: str) -> int | None:
        """Withdraw the open ask if the corrected optimiser no longer asks its point; its id, or ``None``."""
        r = c.execute("SELECT id, unit_json FROM asks WHERE status = 'open'").fetchone()
        if r is None:
            return None
        want = self.optimizer(c).ask()
        if want is not None and np.allclose(np.asarray(json.loads(r[1]), float), want, rtol=0, atol=1e-9):
            return None
        c.execute("UPDATE asks SET status = 'withdrawn' WHERE id = ?", (int(r[0]),))
        c.execute(
            "INSERT INTO corrections (ask_id, action, forced, why, made) VALUES (?, 'withdraw', 0, ?, ?)",
            (int(r[0]), why, _now()),
        )
        return int(r[0])

    def amend(self, ask_id: int, value: float, *, reason: str, force: bool = False) -> dict[str, Any]:
        """Correct the measured value of told trial ``ask_id`` [-] (a successful measurement ``value``
        [objective unit]).

        Nothing is deleted: the told value and every earlier correction stay in :meth:`log`, with
        their times and reasons; queries and the optimiser use the latest value. ``reason``
        (required) says why. ``value`` is checked as in :meth:`tell` (finite; plausible, judged
        against the other trials, unless ``force``). The optimiser is replayed from the corrected
        history; an open ask it would no longer make is withdrawn (see :meth:`_replay`). A
        retracted trial amended is back in the history. Returns ``{"trial", "value", "withdrawn"}``.
        """
        if not str(reason).strip():
            raise ParameterError("amend needs --reason TEXT: why the told value is wrong")
        value = float(value)
        with self._tx() as c:
            st = self._told_ask(c, ask_id, "amend")
            if st != "told":
                raise StoreError(
                    f"{self.path}: trial #{ask_id} is {st}, not told; only a told value can be amended "
                    f"(tell it with 'trial tell --ask {ask_id} VALUE')"
                )
            self._check_value(value, force=force, conn=c, exclude=int(ask_id))
            c.execute(
                "INSERT INTO corrections (ask_id, action, value, status, outcome, forced, why, made) "
                "VALUES (?, 'amend', ?, 'success', ?, ?, ?, ?)",
                (int(ask_id), value, Reason.SUCCESS.label, int(bool(force)), str(reason), _now()),
            )
            gone = self._withdraw_stale(c, f"superseded: trial #{ask_id} was amended")
        return {"trial": int(ask_id), "value": value, "forced": bool(force), "withdrawn": gone}

    def retract(self, ask_id: int, *, reason: str) -> dict[str, Any]:
        """Take told trial ``ask_id`` [-] out of the study (or withdraw it, if it is the open ask).

        Nothing is deleted: the trial and its values stay in :meth:`history` (status
        ``retracted``) and :meth:`log`; queries (the best trial) and the optimiser leave it out,
        so Nelder-Mead asks its point again (re-measure it) unless a correction changed the path.
        Returns ``{"trial", "withdrawn"}``.
        """
        if not str(reason).strip():
            raise ParameterError("retract needs --reason TEXT: why the trial does not count")
        with self._tx() as c:
            st = self._told_ask(c, ask_id, "retract")
            if st == "open":
                c.execute("UPDATE asks SET status = 'withdrawn' WHERE id = ?", (int(ask_id),))
                c.execute(
                    "INSERT INTO corrections (ask_id, action, forced, why, made) VALUES (?, 'withdraw', 0, ?, ?)",
                    (int(ask_id), str(reason), _now()),
                )
                return {"trial": int(ask_id), "withdrawn": int(ask_id)}
            if st == "withdrawn":
                raise StoreError(f"{self.path}: trial #{ask_id} was already withdrawn")
            last = c.execute(
                "SELECT action FROM corrections WHERE ask_id = ? AND action != 'withdraw' ORDER BY id DESC",
                (int(ask_id),),
            ).fetchone()
            if last and last[0] == "retract":
                raise StoreError(
                    f"{self.path}: trial #{ask_id} is already retracted (amend it to bring it back with a value)"
                )
            c.execute(
                "INSERT INTO corrections (ask_id, action, forced, why, made) VALUES (?, 'retract', 0, ?, ?)",
                (int(ask_id), str(reason), _now()),
            )
            gone = self._withdraw_stale(c, f"superseded: trial #{ask_id} was retracted")
        return {"trial": int(ask_id), "withdrawn": gone}

    def log(self) -> Any:
        """Every told value and correction in the order made, a :class:`pandas.DataFrame`.

        Columns ``trial, action (tell, amend, retract, withdraw), value, status, outcome, forced,
        note, at``: ``note`` is the tell's notes or the correction's reason.
        """
        import pandas as pd

        rows = [
            {
                "trial": int(r[0]),
                "action": "tell",
                "value": r[1] if r[1] is not None else math.nan,
                "status": r[2],
                "outcome": r[3] or (Reason.SUCCESS.label if r[2] == "success" else Reason.MODEL_ERROR.label),
                "forced": bool(r[4]),
                "note": r[5],
                "at": r[6],
                "_order": (r[6], 0, int(r[0])),
            }
            for r in self._conn.execute(
                "SELECT ask_id, value, status, reason, forced, notes, told FROM tells ORDER BY ask_id"
            ).fetchall()
        ]
        for r in self._conn.execute(
            "SELECT id, ask_id, action, value, status, outcome, forced, why, made FROM corrections ORDER BY id"
        ).fetchall():
            rows.append(
                {
                    "trial": int(r[1]),
                    "action": r[2],
                    "value": r[3] if r[3] is not None else math.nan,
                    "status": r[4] or ("retracted" if r[2] == "retract" else "withdrawn"),
                    "outcome": r[5] or "",
                    "forced": bool(r[6]),
                    "note": r[7],
                    "at": r[8],
                    "_order": (r[8], 1, int(r[0])),
                }
            )
        cols = ["trial", "action", "value", "status", "outcome", "forced", "note", "at"]
        if not rows:
            return pd.DataFrame(columns=cols)
        rows.sort(key=lambda d: d["_order"])
        return pd.DataFrame(rows)[cols]

    # -- reports ------------------------------------------------------------------------------
    def history(self) -> Any:
        """Every ask and its latest told value, a :class:`pandas.DataFrame` (one row per trial, in order).

        Columns: ``trial, kind, <parameters>, value, status, reason, best_so_far, ask_status, asked,
        told, notes, forced, corrections, replayed`` and ``metric_<name>`` for extra measured
        quantities. ``value``/``status``/``reason`` are the latest (amended) ones; a retracted trial
        has status ``retracted`` and no value, a withdrawn ask ``withdrawn``; ``reason`` is the
        outcome's :class:`~aquarom.results.Reason` label (``""`` while open); ``forced``: stored
        with ``force`` (outside the plausible range); ``corrections``: how many amendments or
        retractions; ``replayed``: whether the optimiser uses it (``False``: superseded by a
        correction, or retracted). Every told value: :meth:`log`.
        """
        import pandas as pd

        _, used, trials = self._replay()
        by_id = {t.id: t for t in trials}
        rows = []
        best = math.inf
        for r in self._conn.execute(
            "SELECT a.id, a.kind, a.params_json, a.status, a.created, t.metrics_json, t.notes, t.told "
            "FROM asks a LEFT JOIN tells t ON t.ask_id = a.id ORDER BY a.id"
        ).fetchall():
            t = by_id[int(r[0])]
            params = json.loads(r[2])
            row = {"trial": int(r[0]), "kind": r[1], **params, "ask_status": r[3], "asked": r[4]}
            if r[3] == "told":
                if t.retracted:
                    value, status, reason = math.nan, "retracted", t.outcome or ""
                else:
                    best = min(best, self._objective(t.value, t.status))
                    value = t.value if t.value is not None else math.nan
                    status, reason = t.status, t.outcome or ""
                row.update(
                    {
                        "value": value,
                        "status": status,
                        "reason": reason,
                        "best_so_far": (-best if self.direction == "max" else best)
                        if math.isfinite(best)
                        else math.nan,
                        "notes": r[6],
                        "told": r[7],
                    }
                )
                for k, v in json.loads(r[5]).items():
                    row[f"metric_{k}"] = v
            else:
                row.update(
                    {
                        "value": math.nan,
                        "status": "open" if r[3] == "open" else "withdrawn",
                        "reason": "",
                        "best_so_far": math.nan,
                        "notes": "",
                        "told": "",
                    }
                )
            row.update({"forced": t.forced, "corrections": t.corrections, "replayed": t.id in used})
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
            "forced",
            "corrections",
            "replayed",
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
                "trials_retracted": int((told["status"] == "retracted").sum()) if len(told) else 0,
                "trials_superseded": int(((told["status"] != "retracted") & ~told["replayed"].astype(bool)).sum())
                if len(told)
                else 0,
                "trials_forced": int(told["forced"].astype(bool).sum()) if len(told) else 0,
                "corrections": int(self._conn.execute("SELECT COUNT(*) FROM corrections").fetchone()[0]),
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
