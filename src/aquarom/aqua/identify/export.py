"""Identified models as versioned JSON: parameters with units and intervals, and where they came from.

:func:`export_model` writes the result of :func:`~aquarom.aqua.identify.fit` or
:func:`~aquarom.aqua.identify.fit_axes` as one JSON document (written atomically)::

    {"schema": "aquarom.aqua.identified-model", "schema_version": 1,
     "aquarom_version": "...", "created_utc": "...",
     "axes": {"pitch": {"model": {...AxisModel.to_dict()...}, "damping": "linear",
                        "parameters": [{"name": "k1", "value": ..., "unit": "N m/rad", "free": true,
                                        "se": ..., "ci95": [lo, hi],
                                        "bootstrap_se": ..., "bootstrap_ci95": [lo, hi]}, ...],
                        "fit": {"sigma_deg": ..., "fit_pct_mean": ..., "white_noise": ..., ...},
                        "warnings": [...]}},
     "provenance": {"sources": [{"path": ..., "sha256": ..., "t_start_s": ..., "t_end_s": ...,
                                 "samples": ...}, ...], "options": {...}}}

Non-finite numbers are written as the strings ``"nan"``, ``"inf"``, ``"-inf"``.
:func:`load_model` reads it back as an :class:`IdentifiedModel` (the models are rebuilt and
validated by :meth:`AxisModel.from_dict <aquarom.params.Params.from_dict>`); a document of
another schema, or of a newer schema version than this aquarom knows, is refused with a
:class:`~aquarom.errors.DataFormatError` naming what was found. ``aquarom aqua simulate
--model``, ``aquarom aqua characterize --model`` and ``AquaAttitude-v0``
(``gymnasium.make("AquaAttitude-v0", model="model.json")``) load it.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ...errors import DataFormatError, ParameterError
from ...jsonutil import write_json_atomic
from ..params import AxisModel
from ..recording import file_sha256
from .axes import AxesFit
from .results import FitResult

__all__ = ["MODEL_SCHEMA", "MODEL_SCHEMA_VERSION", "IdentifiedModel", "export_model", "load_model"]

#: The schema name of an identified-model JSON document.
MODEL_SCHEMA = "aquarom.aqua.identified-model"
#: The schema version this aquarom writes (and the newest it reads).
MODEL_SCHEMA_VERSION = 1


def _num(v: Any) -> Any:
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, dict):
        return {k: _num(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_num(x) for x in v]
    return v


def _float(v: Any) -> float:
    if isinstance(v, str):
        return float(v)  # "nan", "inf", "-inf"
    return float(v)


def _back(v: Any) -> Any:
    """The strings ``"nan"``, ``"inf"``, ``"-inf"`` of :func:`_num` back to floats (recursively)."""
    if isinstance(v, str) and v in ("nan", "inf", "-inf"):
        return float(v)
    if isinstance(v, dict):
        return {k: _back(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_back(x) for x in v]
    return v


def _version() -> str:
    from ... import __version__

    return str(__version__)


@dataclass(frozen=True)
class IdentifiedModel:
    """An identified model loaded from JSON (:func:`load_model`).

    Attributes
    ----------
    models: ``{axis: AxisModel}``.
    parameters: ``{axis: [parameter dicts: name, value, unit, free, se, ci95, bootstrap_ci95]}`` (non-finite
    numbers as floats again).
    fits: ``{axis: fit summary (sigma, fit %, white-noise test, ...)}``.
    provenance: the data sources (paths, SHA-256, time ranges) and options.
    aquarom_version: the version that wrote the file.
    schema_version: the file's schema version [-].
    path: where it was read from.
    """

    models: dict[str, AxisModel]
    parameters: dict[str, list[dict[str, Any]]]
    fits: dict[str, dict[str, Any]] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    aquarom_version: str = ""
    schema_version: int = MODEL_SCHEMA_VERSION
    path: str = ""

    @property
    def axes(self) -> tuple[str, ...]:
        """The axes the file holds."""
        return tuple(self.models)

    def model(self, axis: str | None = None) -> AxisModel:
        """The model of ``axis`` (``None``: the only one; an error naming the axes when ambiguous or absent)."""
        if axis is None:
            if len(self.models) != 1:
                raise ParameterError(f"{self.path or 'the model file'} holds axes {', '.join(self.axes)}: name one")
            return next(iter(self.models.values()))
        if axis not in self.models:
            raise ParameterError(
                f"{self.path or 'the model file'} has no {axis} model; it holds {', '.join(self.axes) or 'none'}"
            )
        return self.models[axis]

    def intervals(self, axis: str | None = None, kind: str = "auto") -> dict[str, tuple[float, float]]:
        """``{name: (low, high)}`` [SI] of the free parameters of ``axis``: the 95 % intervals, ``kind`` =
        ``"white"``, ``"bootstrap"`` or ``"auto"`` (the bootstrap's where present, else the white-noise ones)."""
        if kind not in ("auto", "white", "bootstrap"):
            raise ParameterError(f"kind = {kind!r} is not valid: must be auto, white or bootstrap")
        ax = self.model(axis).axis
        out = {}
        for p in self.parameters.get(ax, []):
            if not p.get("free"):
                continue
            w = [_float(v) for v in p.get("ci95", ["nan", "nan"])]
            b = [_float(v) for v in p.get("bootstrap_ci95", ["nan", "nan"])]
            use = b if (kind == "bootstrap" or (kind == "auto" and all(map(math.isfinite, b)))) else w
            if all(map(math.isfinite, use)):
                out[p["name"]] = (use[0], use[1])
        return out


def _sources_of(fit: FitResult) -> list[dict[str, Any]]:
    out = []
    for name, p in fit.predictions.items():
        if p.get("role") != "estimation":
            continue
        t = np.asarray(p["t"])
        src: dict[str, Any] = {"path": name, "t_start_s": float(t[0]), "t_end_s": float(t[-1]), "samples": int(t.size)}
        path = Path(name)
        src["sha256"] = file_sha256(path) if path.is_file() else ""
        src["axes"] = [fit.model.axis]
        out.append(src)
    return out


def _axis_doc(fit: FitResult) -> dict[str, Any]:
    s = fit.summary("estimation")
    return {
        "model": fit.model.to_dict(),
        "damping": fit.damping,
        "parameters": [e.to_dict() for e in fit.estimates],
        "fit": {
            "sigma_deg": fit.sigma_deg,
            "n": fit.n,
            "fit_pct_mean": s.get("fit_pct_mean", math.nan),
            "white_noise": fit.white_noise,
            "ljung_box_p_min": fit.diagnostics.get("ljung_box_p_min", math.nan),
            "identifiable": fit.identifiable,
            "bootstrap_resamples": fit.bootstrap.get("resamples", 0),
            "multiple_shooting_segment_s": fit.shooting.get("segment_s"),
            "shooting": fit.optimizer.get("shooting"),
            "drift": fit.optimizer.get("drift"),
        },
        "warnings": list(fit.warnings),
    }


def export_model(
    result: FitResult | AxesFit | Mapping[str, FitResult],
    path: str | Path,
    *,
    sources: Sequence[str | Path | Mapping[str, Any]] | None = None,
) -> Path:
    """Write the identified model(s) of ``result`` to ``path`` as versioned JSON (see the module docstring).

    ``sources`` overrides the data provenance: file paths (hashed here) or dicts; by default
    it is taken from the result (the recordings of an :class:`AxesFit`, the estimation logs
    of a :class:`FitResult` with their time ranges).
    """
    path = Path(path)
    if path.suffix.lower() != ".json":
        raise ParameterError(f"model file {str(path)!r} must end in .json")
    options: dict[str, Any] = {}
    if isinstance(result, FitResult):
        fits = {result.model.axis: result}
        srcs = _sources_of(result)
    elif isinstance(result, AxesFit):
        fits = dict(result.results)
        srcs = [dict(s, path=s["name"]) for s in result.sources]
        options = dict(result.options)
    elif isinstance(result, Mapping) and result and all(isinstance(v, FitResult) for v in result.values()):
        fits = dict(result)
        srcs = [s for f in fits.values() for s in _sources_of(f)]
    else:
        raise ParameterError(
            f"result must be a FitResult, an AxesFit or {{axis: FitResult}}, got {type(result).__name__}"
        )
    for a, f in fits.items():
        if f.model.axis != a:
            raise ParameterError(f"result for axis {a!r} is a fit of the {f.model.axis} axis")
    if sources is not None:
        srcs = []
        for s in sources:
            if isinstance(s, Mapping):
                srcs.append(dict(s))
            else:
                p = Path(s)
                if not p.is_file():
                    raise ParameterError(f"sources: {str(p)!r} is not a file")
                srcs.append({"path": str(p), "sha256": file_sha256(p)})
    doc = {
        "schema": MODEL_SCHEMA,
        "schema_version": MODEL_SCHEMA_VERSION,
        "aquarom_version": _version(),
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "axes": {a: _axis_doc(f) for a, f in fits.items()},
        "provenance": {"sources": srcs, "options": options},
    }
    write_json_atomic(path, _num(doc))
    return path


def load_model(path: str | Path) -> IdentifiedModel:
    """Read an identified-model JSON written by :func:`export_model`; refuse a foreign or newer one."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise DataFormatError(f"{path}: no such model file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataFormatError(f"{path}: not a readable JSON model file ({exc})") from None
    if not isinstance(doc, dict) or doc.get("schema") != MODEL_SCHEMA:
        found = doc.get("schema") if isinstance(doc, dict) else type(doc).__name__
        raise DataFormatError(
            f"{path}: not an aquarom identified model (schema {found!r}; expected {MODEL_SCHEMA!r}, "
            "written by `aquarom aqua fit --export` or aquarom.aqua.identify.export_model)"
        )
    ver = doc.get("schema_version")
    if not isinstance(ver, int) or isinstance(ver, bool) or ver < 1:
        raise DataFormatError(f"{path}: schema_version = {ver!r} is not a positive integer")
    if ver > MODEL_SCHEMA_VERSION:
        raise DataFormatError(
            f"{path}: schema_version {ver} is newer than this aquarom reads (up to {MODEL_SCHEMA_VERSION}; the file "
            f"was written by aquarom {doc.get('aquarom_version', '?')}, this is {_version()}). Remedy: upgrade aquarom"
        )
    axes = doc.get("axes")
    if not isinstance(axes, dict) or not axes:
        raise DataFormatError(f"{path}: 'axes' must be a non-empty object {{axis: model}}")
    models, params, fits = {}, {}, {}
    for a, entry in axes.items():
        try:
            m = AxisModel.from_dict(entry["model"])
        except (KeyError, TypeError) as exc:
            raise DataFormatError(f"{path}: axis {a!r} has no valid 'model' ({exc})") from None
        except ParameterError as exc:
            raise DataFormatError(f"{path}: axis {a!r}: {exc}") from None
        if m.axis != a:
            raise DataFormatError(f"{path}: the model under axis {a!r} is a {m.axis} model")
        models[a] = m
        params[a] = [_back(q) for q in entry.get("parameters", [])]
        fits[a] = _back(dict(entry.get("fit", {})))
    return IdentifiedModel(
        models,
        params,
        fits,
        dict(doc.get("provenance", {})),
        str(doc.get("aquarom_version", "")),
        ver,
        str(path),
    )
