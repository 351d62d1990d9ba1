"""Durable, resumable sweep storage: one file per finished chunk.

A :class:`ChunkStore` is a directory::

    DIR/manifest.json          the grid, the metrics, the inputs, the chunk size, a fingerprint
    DIR/chunks/c0000012.npz    one file per finished chunk (flat points [start, stop))

A chunk file holds one float64 array per metric (``m_<name>``), ``reason`` (int16: the
:class:`~aquarom.results.Reason` of each point), ``status`` (int8: 1 success, 2 failed;
kept so that stores stay readable by aquarom 0.1), ``message`` and ``range``. Chunks
written before reasons were stored have no ``reason``: their failed points read as
:attr:`Reason.MODEL_ERROR <aquarom.results.Reason.MODEL_ERROR>` (the cause was not
recorded), so such a store resumes as it is.

Every file is written to a temporary name in the same directory, flushed to disk
(``fsync``) and renamed into place (``os.replace``, atomic on POSIX), so a crash
or ``kill -9`` at any moment leaves either a complete chunk or none; leftover
temporary files are ignored and removed on the next open. A re-run with the same
manifest skips the finished chunks; a different grid, metric list or input set
in the same directory is refused (:class:`~aquarom.errors.StoreError`) with
what differs.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from ..contract import deprecated
from ..dataio import atomic_path, describe_file
from ..errors import ForeignFileError, StoreError
from ..jsonutil import to_jsonable, write_json_atomic
from ..optimize.evaluator import status_codes
from ..results import Reason
from .grid import Grid

__all__ = [
    "ChunkStore",
    "Assembled",
    "fingerprint",
    "reasons_of_status",
    "STATUS_PENDING",
    "STATUS_SUCCESS",
    "STATUS_FAILED",
    "STATUS_MEANINGS",
]

#: status codes of a grid point (the ``status`` variable of a sweep dataset, derived from its reason)
STATUS_PENDING = 0
STATUS_SUCCESS = 1
STATUS_FAILED = 2
STATUS_MEANINGS = ("pending", "success", "failed")

FORMAT = "aquarom-sweep-store"
#: manifest format version (chunks gained ``reason`` without a manifest change: old readers still read them)
VERSION = 1


class Assembled(NamedTuple):
    """Flat arrays over a store's whole grid: metrics, a :class:`~aquarom.results.Reason` code and a message per point."""

    metrics: dict[str, np.ndarray]
    reason: np.ndarray
    message: np.ndarray


def reasons_of_status(status: np.ndarray) -> np.ndarray:
    """Reason codes (int16) of old status codes: 0 -> not_run, 1 -> success, 2 -> model_error.

    Parameters
    ----------
    status:
        Status codes of a store written before the :class:`~aquarom.results.Reason` codes [-].
    """
    s = np.asarray(status)
    return np.where(
        s == STATUS_SUCCESS, Reason.SUCCESS, np.where(s == STATUS_PENDING, Reason.NOT_RUN, Reason.MODEL_ERROR)
    ).astype(np.int16)


def _as_reasons(codes: Any, what: str) -> np.ndarray:
    """Reason codes from ``codes``; an int8 array is the old status code (deprecated)."""
    a = np.asarray(codes)
    if a.dtype == np.int8:
        deprecated(f"{what} with int8 status codes", "Reason codes (int16, aquarom.results.Reason)")
        return reasons_of_status(a)
    return a.astype(np.int16)


def fingerprint(grid: Grid, metrics: Sequence[str], inputs: Mapping[str, Any]) -> str:
    """SHA-256 of what defines a sweep's results: axes (names, values, units), metrics, inputs."""
    key = {
        "axes": [{"name": a.name, "unit": a.unit, "values": [float(v).hex() for v in a.values]} for a in grid.axes],
        "metrics": list(metrics),
        "inputs": to_jsonable(dict(inputs)),
    }
    text = json.dumps(key, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class ChunkStore:
    """A directory of finished sweep chunks plus their manifest.

    Use :meth:`open` (create or resume). Only one process writes a store at a
    time (the sweep's driver); workers return results to it.
    """

    def __init__(self, path: Path, manifest: dict[str, Any]) -> None:
        self.path = Path(path)
        self.manifest = manifest
        self.chunk_dir = self.path / "chunks"

    # -- opening -----------------------------------------------------------------
    @classmethod
    def open(
        cls,
        path: str | Path,
        grid: Grid,
        metrics: Sequence[str],
        *,
        chunk_size: int,
        inputs: Mapping[str, Any] | None = None,
        metric_units: Mapping[str, str] | None = None,
        attrs: Mapping[str, Any] | None = None,
    ) -> ChunkStore:
        """Create the store, or reopen it if it holds the same sweep.

        Raises :class:`StoreError` if the directory holds a different sweep (or
        something that is not a sweep store).
        """
        path = Path(path)
        inputs = dict(inputs or {})
        fp = fingerprint(grid, metrics, inputs)
        mpath = path / "manifest.json"
        if path.exists() and not path.is_dir():
            raise ForeignFileError(
                f"{path} is {describe_file(path)}, not a sweep chunk store (a directory); choose another --store path"
            )
        if mpath.exists():
            try:
                manifest = json.loads(mpath.read_text())
            except (OSError, ValueError) as exc:
                raise StoreError(
                    f"{mpath}: unreadable sweep manifest ({exc}); remove the directory to start again"
                ) from exc
            if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
                got = manifest.get("format") if isinstance(manifest, dict) else type(manifest).__name__
                raise StoreError(f"{path} is not an aquarom sweep store (manifest format {got!r})")
            _check_version(path, manifest)
            if manifest.get("fingerprint") != fp:
                raise StoreError(
                    f"{path} holds a different sweep ({_describe_difference(manifest, grid, metrics, inputs)}); "
                    f"use another directory, or delete this one to discard its {len(list((path / 'chunks').glob('c*.npz')))} finished chunk(s)"
                )
            store = cls(path, manifest)
            store._remove_temporaries()
            return store
        if path.exists() and any(path.iterdir()):
            raise StoreError(f"{path} exists, is not empty and is not a sweep store; choose another directory")
        manifest = {
            "format": FORMAT,
            "version": VERSION,
            "fingerprint": fp,
            "axes": grid.to_dict(),
            "metrics": list(metrics),
            "metric_units": dict(metric_units or {}),
            "chunk_size": int(chunk_size),
            "n_points": grid.size,
            "n_chunks": len(grid.chunks(chunk_size)),
            "inputs": to_jsonable(inputs),
            "attrs": to_jsonable(dict(attrs or {})),
        }
        (path / "chunks").mkdir(parents=True, exist_ok=True)
        write_json_atomic(mpath, manifest)  # syncs the directory entry too
        return cls(path, manifest)

    @classmethod
    def load(cls, path: str | Path) -> ChunkStore:
        """Open an existing store read-only (to inspect or assemble it)."""
        path = Path(path)
        mpath = path / "manifest.json"
        if not mpath.exists():
            raise StoreError(f"{path} is not an aquarom sweep store (no manifest.json)")
        try:
            manifest = json.loads(mpath.read_text())
        except (OSError, ValueError) as exc:
            raise ForeignFileError(f"{mpath}: unreadable sweep manifest ({exc}); not an aquarom sweep store") from exc
        if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
            raise StoreError(f"{path} is not an aquarom sweep store")
        _check_version(path, manifest)
        return cls(path, manifest)

    # -- properties --------------------------------------------------------------------
    @property
    def grid(self) -> Grid:
        """The swept grid."""
        return Grid.from_dict(self.manifest["axes"])

    @property
    def metrics(self) -> list[str]:
        """The stored metrics' names."""
        return list(self.manifest["metrics"])

    @property
    def chunk_size(self) -> int:
        """Points per chunk."""
        return int(self.manifest["chunk_size"])

    def chunk_ranges(self) -> list[tuple[int, int]]:
        """Flat point ranges ``[(start, stop), ...]`` of every chunk."""
        return self.grid.chunks(self.chunk_size)

    def _chunk_path(self, i: int) -> Path:
        return self.chunk_dir / f"c{i:07d}.npz"

    def _remove_temporaries(self) -> None:
        for tmp in self.chunk_dir.glob(".*.tmp*"):  # atomic_path's temporaries of killed writes
            try:
                tmp.unlink()
            except OSError:  # pragma: no cover
                pass

    def done(self) -> set[int]:
        """Indices of the finished chunks."""
        out = set()
        for p in self.chunk_dir.glob("c*.npz"):
            try:
                out.add(int(p.stem[1:]))
            except ValueError:
                continue
        return out

    # -- chunks ------------------------------------------------------------------------
    def write_chunk(
        self,
        i: int,
        metrics: Mapping[str, np.ndarray],
        reason: np.ndarray,
        message: Sequence[str],
        *,
        warnings: Sequence[str] = (),
    ) -> Path:
        """Store chunk ``i`` atomically (temp file, fsync, rename); ``reason``: a Reason code per point.

        Parameters
        ----------
        i:
            Chunk index.
        metrics:
            ``{metric: values}``, one value per point of the chunk, each metric in the unit its name
            ends with [SI].
        reason:
            One :class:`~aquarom.results.Reason` code per point [-].
        message:
            One message per point (empty on success).
        warnings:
            One text per point: the warnings its evaluation raised (empty when none); none given: no
            point warned.
        """
        start, stop = self.chunk_ranges()[i]
        if len(warnings) not in (0, stop - start):
            raise StoreError(f"chunk {i}: {len(warnings)} warning texts for {stop - start} points")
        codes = _as_reasons(reason, "ChunkStore.write_chunk")
        arrays: dict[str, np.ndarray] = {f"m_{k}": np.asarray(metrics[k], float) for k in self.metrics}
        arrays["reason"] = codes
        arrays["status"] = status_codes(codes)
        arrays["message"] = (
            np.asarray([str(m) for m in message], dtype=str) if len(message) else np.zeros(0, dtype="<U1")
        )
        if any(warnings):
            arrays["warnings"] = np.asarray([str(w) for w in warnings], dtype=str)
        arrays["range"] = np.asarray([start, stop], np.int64)
        final = self._chunk_path(i)
        savez: Any = np.savez  # (its stub reads **arrays as its own keywords)
        with atomic_path(final) as tmp, open(tmp, "wb") as fh:
            savez(fh, **arrays)
        return final

    def read_chunk(self, i: int) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
        """``(metrics, reason, message)`` of finished chunk ``i`` (reasons of an old chunk: from its status)."""
        path = self._chunk_path(i)
        start, stop = self.chunk_ranges()[i]
        try:
            with np.load(path, allow_pickle=False) as z:
                metrics = {k: z[f"m_{k}"] for k in self.metrics}
                reason = z["reason"].astype(np.int16) if "reason" in z.files else reasons_of_status(z["status"])
                message = z["message"]
                rng = z["range"]
        except Exception as exc:
            raise StoreError(f"{path}: damaged chunk file ({exc}); delete it and re-run to recompute it") from exc
        if tuple(int(v) for v in rng) != (start, stop) or reason.shape != (stop - start,):
            raise StoreError(
                f"{path}: chunk holds points {rng.tolist()}, expected [{start}, {stop}); delete it and re-run"
            )
        return metrics, reason, message

    def read_warnings(self, i: int) -> np.ndarray:
        """The warnings of each point of finished chunk ``i`` (``""`` where none; a chunk without any: all ``""``)."""
        path = self._chunk_path(i)
        start, stop = self.chunk_ranges()[i]
        try:
            with np.load(path, allow_pickle=False) as z:
                got = z["warnings"].astype(object) if "warnings" in z.files else None
        except Exception as exc:
            raise StoreError(f"{path}: damaged chunk file ({exc}); delete it and re-run to recompute it") from exc
        if got is None:
            return np.full(stop - start, "", dtype=object)
        if got.shape != (stop - start,):
            raise StoreError(f"{path}: {got.size} warning texts for {stop - start} points; delete it and re-run")
        return got

    def assemble_warnings(self) -> np.ndarray:
        """The warnings of every point over the whole grid (``""`` where none, or not run yet)."""
        out = np.full(int(self.manifest["n_points"]), "", dtype=object)
        ranges = self.chunk_ranges()
        for i in sorted(self.done()):
            if i < len(ranges):
                start, stop = ranges[i]
                out[start:stop] = self.read_warnings(i)
        return out

    def assemble(self) -> Assembled:
        """Flat ``(metrics, reason, message)`` over the whole grid; pending points are ``not_run`` and NaN."""
        n = int(self.manifest["n_points"])
        metrics = {k: np.full(n, np.nan) for k in self.metrics}
        reason = np.full(n, Reason.NOT_RUN, np.int16)
        message = np.full(n, "", dtype=object)
        ranges = self.chunk_ranges()
        for i in sorted(self.done()):
            if i >= len(ranges):
                continue
            m, r, msg = self.read_chunk(i)
            start, stop = ranges[i]
            for k in self.metrics:
                metrics[k][start:stop] = m[k]
            reason[start:stop] = r
            message[start:stop] = msg.astype(object) if msg.size else ""
        return Assembled(metrics, reason, message)


def _check_version(path: Path, manifest: Mapping[str, Any]) -> None:
    v = manifest.get("version", 1)
    if not isinstance(v, int) or v > VERSION:
        raise StoreError(
            f"{path} was written by a newer aquarom (sweep store version {v}, this one reads <= {VERSION})"
        )


def _describe_difference(
    manifest: Mapping[str, Any], grid: Grid, metrics: Sequence[str], inputs: Mapping[str, Any]
) -> str:
    old_axes = {a["name"]: a for a in manifest.get("axes", [])}
    parts = []
    new_names = [a.name for a in grid.axes]
    if list(old_axes) != new_names:
        parts.append(f"axes {list(old_axes)} there, {new_names} now")
    else:
        for a in grid.axes:
            old = np.asarray(old_axes[a.name]["values"], float)
            if old.shape != a.values.shape or not np.array_equal(old, a.values):
                parts.append(
                    f"axis {a.name!r}: {old.size} values in [{old.min():g}, {old.max():g}] there, "
                    f"{a.size} in [{a.values.min():g}, {a.values.max():g}] now"
                )
    if list(manifest.get("metrics", [])) != list(metrics):
        parts.append(f"metrics {manifest.get('metrics')} there, {list(metrics)} now")
    old_inputs = manifest.get("inputs", {})
    new_inputs = to_jsonable(dict(inputs))
    changed = sorted(k for k in set(old_inputs) | set(new_inputs) if old_inputs.get(k) != new_inputs.get(k))
    if changed:
        parts.append(f"inputs differ in {', '.join(changed)}")
    return "; ".join(parts) or "fingerprints differ"
