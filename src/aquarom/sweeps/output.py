"""Sweep results as self-describing xarray Datasets, saved as NetCDF or Zarr.

Layout of a sweep dataset:

* one dimension (and coordinate, with ``units``) per axis, in grid order;
* one float64 variable per metric (``units``, ``long_name``); NaN where a point
  failed or is still pending;
* ``reason`` (int16): the :class:`~aquarom.results.Reason` of each point -- ``success``,
  ``not_run`` (pending) or the cause of a failure (``max_steps``, ``blow_up``,
  ``model_error``...), with CF ``flag_values`` / ``flag_meanings``;
* ``status`` (int8): 0 pending, 1 success, 2 failed (derived from ``reason``; CF flags);
  ``message`` (text): why a point failed, ending with the remedy;
* attributes: ``title``, ``inputs_json`` (model, parameters, gait... everything
  that defines the numbers), ``axes_json`` (the ``--vary`` specs), ``run_json``
  (executor, timings), ``n_points``, ``n_success``, ``n_failed``, ``n_pending``,
  ``failures_json`` (the failed points counted by cause, :func:`failures`),
  ``fingerprint``, ``aquarom_version``, ``created``, ``conventions``, and the identity
  ``aquarom_kind = "sweep"``, ``aquarom_sweep_format`` (:data:`SWEEP_FORMAT`).

:func:`open_dataset` checks that identity before handing the data over: an empty, truncated or
damaged file, another format under a sweep's suffix, a NetCDF/Zarr without our attributes or of a
newer format is refused with :class:`~aquarom.errors.ForeignFileError`, naming the file, what it
is and what was expected (the file is only read). A sweep saved before the identity attributes
existed is recognised by its ``fingerprint`` and ``axes_json`` attributes and ``status`` variable.

:func:`counts` and :func:`failures` read a dataset (also one saved before reasons were
stored: its failed points count as ``model_error``).

:func:`save_dataset` writes ``.nc`` (h5netcdf) or ``.zarr`` by suffix, through a
temporary name and a rename, so the file is never half-written.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Mapping, Sequence
from importlib.metadata import version
from pathlib import Path
from typing import Any

import numpy as np

from ..dataio import atomic_path, describe_file
from ..errors import ForeignFileError, ParameterError
from ..jsonutil import dumps
from ..optimize.evaluator import status_codes
from ..results import Reason
from .grid import Grid
from .store import (
    STATUS_FAILED,
    STATUS_MEANINGS,
    STATUS_PENDING,
    STATUS_SUCCESS,
    ChunkStore,
    _as_reasons,
    fingerprint,
    reasons_of_status,
)

__all__ = [
    "to_dataset",
    "save_dataset",
    "open_dataset",
    "dataset_from_store",
    "inputs_of",
    "counts",
    "failures",
    "reasons_of",
    "REASON_FLAGS",
    "SWEEP_FORMAT",
]

#: format version of a saved sweep (attribute ``aquarom_sweep_format``; 1: the first with the identity)
SWEEP_FORMAT = 1

#: the CF flag attributes of a dataset's ``reason`` variable
REASON_FLAGS: dict[str, Any] = {
    "flag_values": np.array([int(m) for m in Reason], np.int16),
    "flag_meanings": " ".join(m.label for m in Reason),
}


def _version() -> str:
    try:
        return version("aquarom")
    except Exception:  # pragma: no cover
        return "unknown"


def to_dataset(
    grid: Grid,
    metrics: Mapping[str, np.ndarray],
    reason: np.ndarray,
    message: np.ndarray | Sequence[str],
    *,
    metric_units: Mapping[str, str] | None = None,
    metric_docs: Mapping[str, str] | None = None,
    inputs: Mapping[str, Any] | None = None,
    attrs: Mapping[str, Any] | None = None,
    run: Mapping[str, Any] | None = None,
    warnings: np.ndarray | Sequence[str] | None = None,
) -> Any:
    """Build the sweep Dataset from flat (C-order) arrays, one entry per grid point.

    ``metrics`` maps each metric name to its values [unit in ``metric_units``, SI]; ``reason`` holds a
    :class:`~aquarom.results.Reason` code per point [-] and ``message`` its message (empty on success);
    ``warnings`` (when given) the text of the warnings each point raised [-] (empty when none), the
    variable ``warnings``.
    """
    import xarray as xr

    metric_units = dict(metric_units or {})
    metric_docs = dict(metric_docs or {})
    shape = grid.shape
    dims = grid.names
    data_vars: dict[str, Any] = {}
    for k, v in metrics.items():
        data_vars[k] = (
            dims,
            np.asarray(v, float).reshape(shape),
            {"units": metric_units.get(k, "-"), "long_name": metric_docs.get(k, k)},
        )
    rs = _as_reasons(reason, "to_dataset").reshape(shape)
    data_vars["reason"] = (
        dims,
        rs,
        {"long_name": "why each grid point ended (aquarom.results.Reason)", **REASON_FLAGS},
    )
    st = status_codes(rs)
    data_vars["status"] = (
        dims,
        st,
        {
            "long_name": "evaluation status of each grid point",
            "flag_values": np.array([STATUS_PENDING, STATUS_SUCCESS, STATUS_FAILED], np.int8),
            "flag_meanings": " ".join(STATUS_MEANINGS),
        },
    )
    msg = np.empty(len(message), dtype=object)
    msg[:] = [str(m) for m in message]
    data_vars["message"] = (dims, msg.reshape(shape), {"long_name": "why the point failed (empty on success)"})
    if warnings is not None:
        wv = np.empty(len(warnings), dtype=object)
        wv[:] = [str(w) for w in warnings]
        data_vars["warnings"] = (dims, wv.reshape(shape), {"long_name": "the warnings each point raised (empty: none)"})
    coords = {
        a.name: (a.name, np.asarray(a.values, float), {"units": a.unit, "long_name": a.doc or a.name, "vary": a.spec})
        for a in grid.axes
    }
    c = counts(st)
    all_attrs: dict[str, Any] = {
        "title": "aquarom parameter sweep",
        "aquarom_kind": "sweep",
        "aquarom_sweep_format": SWEEP_FORMAT,
        "conventions": (
            "reason: aquarom.results.Reason per point (flag_values/flag_meanings); status: 0 pending (not_run), "
            "1 success, 2 failed (any other reason); failed points are kept, with NaN metrics, their reason and a message"
        ),
        "axes_json": json.dumps(grid.to_dict()),
        "metrics": " ".join(metrics),
        "inputs_json": dumps(dict(inputs or {}), indent=None),
        "fingerprint": fingerprint(grid, list(metrics), dict(inputs or {})),
        "n_points": int(st.size),
        "n_success": c["success"],
        "n_failed": c["failed"],
        "n_pending": c["pending"],
        "failures_json": json.dumps(failures(rs)),
        "aquarom_version": _version(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    if run:
        all_attrs["run_json"] = dumps(dict(run), indent=None)
    for k, v in (attrs or {}).items():
        all_attrs[k] = v if isinstance(v, (str, int, float)) else dumps(v, indent=None)
    return xr.Dataset(data_vars, coords=coords, attrs=all_attrs)


def reasons_of(data: Any) -> np.ndarray:
    """Reason codes (int16) of a sweep dataset, or of an array of reasons.

    A dataset saved before reasons were stored has only ``status``: pending points read as
    ``not_run``, failed ones as ``model_error`` (the cause was not recorded).
    """
    if hasattr(data, "data_vars"):
        if "reason" in data.data_vars:
            return np.asarray(data["reason"].values, np.int16)
        return reasons_of_status(np.asarray(data["status"].values))
    if isinstance(data, (list, tuple)) and data and all(isinstance(v, (Reason, str)) for v in data):
        return np.asarray([int(Reason.parse(v)) for v in data], np.int16)
    return np.asarray(data).astype(np.int16)


def counts(status: Any) -> dict[str, int]:
    """``{"pending", "success", "failed"}`` point counts of a dataset or of an array of status codes (0/1/2)."""
    s = status_codes(reasons_of(status)) if hasattr(status, "data_vars") else np.asarray(status)
    return {name: int(np.count_nonzero(s == code)) for code, name in enumerate(STATUS_MEANINGS)}


def failures(data: Any, *, pending: bool = False) -> dict[str, int]:
    """Failed points counted by cause, most frequent first: ``{"max_steps": 3, "blow_up": 1}``.

    ``data`` is a sweep dataset (see :func:`reasons_of`) or an array of Reason codes. Pending
    points (``not_run``) are left out unless ``pending=True``; empty if nothing failed
    (the same counts as :meth:`aquarom.results.BatchResult.failures`).
    """
    r = reasons_of(data).ravel()
    keep = r != Reason.SUCCESS
    if not pending:
        keep &= r != Reason.NOT_RUN
    codes, n = np.unique(r[keep], return_counts=True)
    pairs = sorted(((Reason(int(c)).label, int(k)) for c, k in zip(codes, n)), key=lambda kv: -kv[1])
    return dict(pairs)


def warning_counts(ds: Any) -> dict[str, int]:
    """Points per distinct warning text of a sweep dataset, most frequent first (empty if none warned).

    A point that raised several warnings (its ``warnings`` text joins them with ``"; "``) counts once
    for each; a dataset without a ``warnings`` variable (made before aquarom kept them) gives ``{}``.
    """
    if "warnings" not in getattr(ds, "data_vars", {}):
        return {}
    tally: dict[str, int] = {}
    for text in np.asarray(ds["warnings"].values, dtype=object).ravel():
        for w in dict.fromkeys(t.strip() for t in str(text or "").split("; ")):
            if w:
                tally[w] = tally.get(w, 0) + 1
    return dict(sorted(tally.items(), key=lambda kv: -kv[1]))


def best_point(ds: Any, metric: str, direction: str = "max") -> tuple[dict[str, float], float]:
    """The best successful grid point of a sweep: ``({axis: value (SI)}, metric value)``.

    ``direction`` is ``"max"`` or ``"min"``; only points whose status is success and whose
    ``metric`` is finite count. Raises :class:`~aquarom.errors.ParameterError` if the metric
    is not in the sweep or no point qualifies.
    """
    if direction not in ("max", "min"):
        raise ParameterError(f"direction = {direction!r} must be 'max' or 'min'")
    if metric not in ds.data_vars:
        known = [v for v in ds.data_vars if v not in ("status", "reason", "message", "warnings")]
        raise ParameterError(f"metric {metric!r} is not in the sweep; metrics: {', '.join(map(str, known))}")
    dims = list(ds["status"].dims)
    z = np.asarray(ds[metric].transpose(*dims).values, dtype=float)
    ok = (np.asarray(ds["status"].values) == 1) & np.isfinite(z)
    if not ok.any():
        raise ParameterError(f"the sweep has no successful point with a finite {metric}")
    score = np.where(ok, z if direction == "max" else -z, -np.inf)
    idx = np.unravel_index(int(np.argmax(score)), z.shape)
    return {d: float(ds[d].values[i]) for d, i in zip(dims, idx)}, float(z[idx])


def inputs_of(ds: Any) -> dict[str, Any]:
    """The ``inputs`` a sweep dataset was computed with (from ``inputs_json``)."""
    return json.loads(ds.attrs.get("inputs_json", "{}"))


def _format(path: Path, role: str = "sweep output") -> str:
    s = path.suffix.lower()
    if s in (".nc", ".nc4", ".netcdf", ".h5"):
        return "netcdf"
    if s == ".zarr":
        return "zarr"
    raise ParameterError(f"{role} {str(path)!r}: unknown format {s or '(no suffix)'!r}; use .nc (NetCDF) or .zarr")


def check_output_path(path: str | Path, overwrite: bool = False) -> Path:
    """Validate an output path before computing (format, parent directory, overwrite)."""
    p = Path(path)
    _format(p)
    if p.exists() and not overwrite:
        raise ParameterError(f"sweep output {str(p)!r} already exists; pass --overwrite (overwrite=True) to replace it")
    if not p.parent.exists():
        raise ParameterError(f"sweep output {str(p)!r}: directory {str(p.parent)!r} does not exist")
    return p


def save_dataset(ds: Any, path: str | Path, *, overwrite: bool = True) -> Path:
    """Write a sweep Dataset to ``.nc`` or ``.zarr`` atomically (temp name + rename)."""
    p = Path(path)
    fmt = _format(p)
    if p.exists() and not overwrite:
        raise ParameterError(f"{p} already exists")
    p.parent.mkdir(parents=True, exist_ok=True)
    ds = ds.copy()
    ds["message"] = ds["message"].astype(object)
    if "warnings" in ds.data_vars:
        ds["warnings"] = ds["warnings"].astype(object)
    if fmt == "netcdf":
        with atomic_path(p) as tmp:
            ds.to_netcdf(tmp, engine="h5netcdf")
        return p
    tmpdir = Path(tempfile.mkdtemp(prefix=p.name + ".", suffix=".tmp", dir=p.parent))
    try:
        target = tmpdir / "data.zarr"
        ds.to_zarr(target, mode="w", consolidated=False)
        if p.exists():
            old = p.with_name(p.name + ".old")
            if old.exists():
                shutil.rmtree(old)
            os.replace(p, old)
            os.replace(target, p)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(target, p)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
    return p


def open_dataset(path: str | Path) -> Any:
    """Open a saved sweep (``.nc`` or ``.zarr``), loaded into memory, after checking it is one.

    Raises :class:`~aquarom.errors.ForeignFileError` (the file untouched) for anything that is
    not an aquarom sweep (see the module docstring).
    """
    import xarray as xr

    p = Path(path)
    if not p.exists():
        raise ParameterError(f"sweep file {str(p)!r} does not exist")
    fmt = _format(p, "sweep file")
    expected = "expected a sweep saved by 'aquarom swimmer sweep --out' (aquarom.sweeps.save_dataset)"
    what = describe_file(p)
    if fmt == "netcdf":
        if p.is_dir():
            raise ForeignFileError(f"{p} is a directory, not a NetCDF sweep file; {expected}")
        if what != "an HDF5/NetCDF-4 file":
            hint = " (aquarom sweeps are NetCDF-4)" if "NetCDF" in what else ""
            raise ForeignFileError(f"{p} is {what}{hint}, not an aquarom sweep; {expected}")
        opener: Any = lambda: xr.open_dataset(p, engine="h5netcdf")  # noqa: E731
    else:
        if not p.is_dir():
            raise ForeignFileError(f"{p} is {what}, not a Zarr sweep (a directory); {expected}")
        opener = lambda: xr.open_zarr(p, consolidated=False)  # noqa: E731
    try:
        with opener() as ds:
            _check_sweep(p, ds, expected)
            return ds.load()
    except ForeignFileError:
        raise
    except Exception as exc:  # h5py/zarr/xarray errors of a truncated or damaged file: one clear line
        raise ForeignFileError(
            f"{p} cannot be read as a sweep ({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else '-'}): "
            f"{what}, truncated or damaged; {expected}, or re-run the sweep"
        ) from exc


def _check_sweep(p: Path, ds: Any, expected: str) -> None:
    """Refuse a dataset that is not an aquarom sweep of a format this aquarom reads."""
    kind = ds.attrs.get("aquarom_kind")
    legacy = kind is None and "fingerprint" in ds.attrs and "axes_json" in ds.attrs and "status" in ds.data_vars
    if kind is None and not legacy:
        names = ", ".join(list(map(str, ds.data_vars))[:6]) or "none"
        raise ForeignFileError(
            f"{p} is a {'Zarr store' if p.is_dir() else 'NetCDF file'} but not an aquarom sweep "
            f"(no aquarom_kind = 'sweep' attribute; variables: {names}); {expected}"
        )
    if kind is not None and kind != "sweep":
        raise ForeignFileError(f"{p} is an aquarom {kind!s} file, not a sweep; {expected}")
    try:
        version = int(ds.attrs.get("aquarom_sweep_format", SWEEP_FORMAT))
    except (TypeError, ValueError):
        version = -1
    if version > SWEEP_FORMAT:
        raise ForeignFileError(
            f"{p} was written by a newer aquarom (sweep format {version}; this aquarom reads up to "
            f"{SWEEP_FORMAT}); upgrade aquarom to open it"
        )
    if version < 1 or "status" not in ds.data_vars:
        raise ForeignFileError(f"{p}: an aquarom sweep without its 'status' variable or a valid format; {expected}")


def dataset_from_store(path: str | Path) -> Any:
    """Assemble whatever a chunk store holds (finished or not) into a Dataset."""
    cs = ChunkStore.load(path)
    m, r, msg = cs.assemble()
    return to_dataset(
        cs.grid,
        m,
        r,
        msg,
        metric_units=cs.manifest.get("metric_units", {}),
        inputs=cs.manifest.get("inputs", {}),
        attrs=cs.manifest.get("attrs", {}),
        warnings=cs.assemble_warnings(),
    )
