"""The swimmer behind the generic workbench: parameter names, bounds, base gaits and parameters.

Names (:func:`resolve`) -- a swept or optimised name is looked up in the gait's
fields first, then in the robot/fluid parameters (:class:`~aquarom.swimmer.SwimmerParams`);
``gait.NAME`` / ``params.NAME`` force one of them. A name ending in ``_deg``
means the field without the suffix, given in degrees (the field must be in rad);
it is converted to SI at once. Unknown names raise
:class:`~aquarom.errors.ParameterError` listing the valid ones.

The batch evaluator that runs the swimmer over such names is
:class:`~aquarom.swimmer.workbench.evaluators.SwimEvaluator` (re-exported here with the
metric helpers, where it used to live).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ... import swimmer as sw
from ...errors import ParameterError
from ...optimize import Space
from ...params import Params, ParamSpec, parse_assignment
from .evaluators import AXIS_METRIC, MODELS, SwimEvaluator, Target, metric_names, metric_unit

__all__ = [
    "Target",
    "resolve",
    "valid_names",
    "SwimEvaluator",
    "metric_names",
    "metric_unit",
    "base_gait",
    "base_params",
    "parse_bounds",
    "parse_point",
    "MODELS",
    "AXIS_METRIC",
    "PAPER_SPACE",
    "paper_space",
]


def _numeric_fields(obj: Params) -> dict[str, ParamSpec]:
    out = {}
    for f in dataclasses.fields(obj):
        spec = f.metadata.get("aquarom")
        v = getattr(obj, f.name)
        if spec is None or spec.choices is not None or isinstance(v, (tuple, Params, str)):
            continue
        out[f.name] = spec
    return out


def valid_names(gait: Params, params: Params) -> list[str]:
    """Every name :func:`resolve` accepts (``_deg`` forms for angles)."""
    names = []
    for obj in (gait, params):
        for n, spec in _numeric_fields(obj).items():
            names.append(n)
            if spec.unit == "rad":
                names.append(n + "_deg")
    return names


def resolve(name: str, gait: Params, params: Params) -> Target:
    """Resolve a user-facing parameter name against the gait, then the robot parameters."""
    given = name.strip()
    forced = None
    base = given
    if "." in base:
        head, _, tail = base.partition(".")
        if head in ("gait", "params", "robot"):
            forced, base = ("params" if head == "robot" else head), tail
    deg = base.endswith("_deg")
    field_name = base[:-4] if deg else base
    for where, obj in (("gait", gait), ("params", params)):
        if forced and where != forced:
            continue
        fields = _numeric_fields(obj)
        if field_name in fields:
            spec = fields[field_name]
            if deg and spec.unit != "rad":
                raise ParameterError(f"{given}: {field_name} is in {spec.unit}, not an angle; drop the _deg suffix")
            if not deg and spec.unit == "rad":
                # an angle given without _deg is taken as SI (rad)
                pass
            return Target(field_name, where, given, math.pi / 180 if deg else 1.0, spec.unit, spec)
    raise ParameterError(
        f"unknown parameter {given!r} for gait {type(gait).__name__} and {type(params).__name__}; valid: "
        + ", ".join(valid_names(gait, params))
    )


def base_gait(gait: str | Params | None = "rowing", assignments: Sequence[str] = ()) -> Any:
    """A gait preset (or object) with ``KEY=VALUE`` changes (``_deg`` names in degrees)."""
    g = sw.as_gait(gait or "rowing")
    if not assignments:
        return g
    changes = {}
    for a in assignments:
        k, v = parse_assignment(a)
        deg = k.endswith("_deg")
        name = k[:-4] if deg else k
        if isinstance(v, str):
            raise ParameterError(f"--gait-set {a!r}: {v!r} is not a number")
        changes[name] = math.radians(v) if deg else v
    try:
        return g.replace(**changes)
    except AttributeError as exc:  # pragma: no cover - a JointTrajectory has no replace
        raise ParameterError(f"gait {type(g).__name__} has no parameters to set") from exc


def base_params(robot: str | Params | None = "trident", assignments: Sequence[str] = ()) -> Any:
    """A robot parameter preset (or object) with ``KEY=VALUE`` changes."""
    p = robot if isinstance(robot, Params) else sw.ROBOTS[robot or "trident"]
    return p.with_assignments(list(assignments)) if assignments else p


# -- the paper's four gait parameters ---------------------------------------------------------------

#: the hardware optimisation's parameters (sec. IV-B) and the bounds of Fig. 5's sweeps:
#: angles 0 .. pi/2, period 0.25 .. 5 s, duty 15 .. 85 %
PAPER_SPACE = {
    "theta_offset": (0.0, math.pi / 2),
    "theta_max": (0.0, math.pi / 2),
    "period": (0.25, 5.0),
    "duty": (0.15, 0.85),
}


def paper_space() -> Space:
    """The four Buehler-clock parameters with Fig. 5's bounds, as a :class:`~aquarom.optimize.Space`."""
    return Space.from_bounds(PAPER_SPACE, units={"theta_offset": "rad", "theta_max": "rad", "period": "s", "duty": "-"})


def parse_bounds(
    specs: Sequence[str], gait: Params, params: Params, *, what: str = "--param"
) -> tuple[Space, tuple[Target, ...]]:
    """``["theta_max_deg=0:90", "period=0.25:5"]`` -> (Space, targets)."""
    names, lo, hi, units, targets = [], [], [], [], []
    for s in specs:
        if "=" not in s:
            raise ParameterError(f"{what} {s!r}: expected NAME=LO:HI, e.g. period=0.25:5 or theta_max_deg=0:90")
        k, _, rng = s.partition("=")
        t = resolve(k, gait, params)
        parts = rng.split(":")
        if len(parts) != 2:
            raise ParameterError(f"{what} {s!r}: bounds are LO:HI")
        try:
            a, b = float(parts[0]), float(parts[1])
        except ValueError:
            raise ParameterError(f"{what} {s!r}: bounds must be numbers") from None
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ParameterError(f"{what} {s!r}: bounds must be finite")
        if not a < b:
            raise ParameterError(f"{what} {s!r}: empty or inverted bounds (LO = {a:g} must be < HI = {b:g})")
        a, b = a * t.scale, b * t.scale
        t.check_range(a, b, what)
        if t.name in names:
            raise ParameterError(f"{what}: {t.name} is given twice")
        names.append(t.name)
        lo.append(a)
        hi.append(b)
        units.append(t.unit)
        targets.append(t)
    return Space(tuple(names), np.array(lo), np.array(hi), tuple(units)), tuple(targets)


def parse_point(specs: Sequence[str], gait: Params, params: Params, *, what: str = "--x0") -> dict[str, float]:
    """``["theta_max_deg=40", "duty=0.3"]`` -> ``{"theta_max": 0.698, "duty": 0.3}`` (SI)."""
    out = {}
    for s in specs:
        if "=" not in s:
            raise ParameterError(f"{what} {s!r}: expected NAME=VALUE")
        k, _, v = s.partition("=")
        t = resolve(k, gait, params)
        try:
            out[t.name] = float(v) * t.scale
        except ValueError:
            raise ParameterError(f"{what} {s!r}: {v!r} is not a number") from None
    return out
