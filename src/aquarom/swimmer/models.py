"""Deprecated module (aquarom 0.1): the swimmer's API moved.

``simulate``/``simulate_batch`` are in :mod:`aquarom.swimmer.simulate` (and :mod:`aquarom.swimmer`),
``SwimResult``/``state_names`` in :mod:`aquarom.swimmer.results`, the metrics in
:mod:`aquarom.swimmer.metrics`, ``pack_params`` in :mod:`aquarom.swimmer.kernels.layout`, the
models' derivation in the docstring of :mod:`aquarom.swimmer.kernels`. Each name still imports
from here, with a warning, until 0.3.0.
"""

from __future__ import annotations

import importlib
from typing import Any

from ..contract import deprecated

_MOVED: dict[str, str] = {
    "simulate": "aquarom.swimmer.simulate",
    "simulate_batch": "aquarom.swimmer.simulate",
    "SwimResult": "aquarom.swimmer.results",
    "state_names": "aquarom.swimmer.results",
    "trajectory_outputs": "aquarom.swimmer.results",
    "METRICS": "aquarom.swimmer.metrics",
    "METRIC_UNITS": "aquarom.swimmer.metrics",
    "METRIC_DOCS": "aquarom.swimmer.metrics",
    "pack_params": "aquarom.swimmer.kernels.layout",
    "BatchResult": "aquarom.results",
}

__all__: list[str] = []


def __getattr__(name: str) -> Any:
    module = _MOVED.get(name)
    if module is None:
        raise AttributeError(f"module 'aquarom.swimmer.models' has no attribute {name!r}")
    deprecated(f"aquarom.swimmer.models.{name}", f"{module}.{name}")
    return getattr(importlib.import_module(module), name)
