"""Comparing damping laws: linear against linear-plus-quadratic, fitted to the same logs (section VI)."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from ..logs import Experiment
from ..params import AxisModel
from .driver import fit
from .problem import DEFAULT_FREE
from .results import FitResult

__all__ = ["DampingComparison", "compare_damping"]


@dataclass(frozen=True)
class DampingComparison:
    """Linear against linear-plus-quadratic damping, fitted to the same logs."""

    linear: FitResult
    quadratic: FitResult

    def rows(self) -> list[dict[str, Any]]:
        out = []
        for label, r in (("linear", self.linear), ("linear+quadratic", self.quadratic)):
            out.append(
                {
                    "damping": label,
                    "k": r.k,
                    "ssr_deg2": r.ssr,
                    "aic": r.aic,
                    "bic": r.bic,
                    "estimation_fit_pct": r.summary("estimation").get("fit_pct_mean", math.nan),
                    "validation_fit_pct": r.summary("validation").get("fit_pct_mean", math.nan),
                    "validation_max_error_deg": r.summary("validation").get("max_error_deg", math.nan),
                }
            )
        return out

    def preferred(self) -> dict[str, str]:
        lin, quad = self.linear, self.quadratic
        pref = {
            "aic": "linear+quadratic" if quad.aic < lin.aic else "linear",
            "bic": "linear+quadratic" if quad.bic < lin.bic else "linear",
        }
        if lin.validation and quad.validation:
            pref["validation"] = (
                "linear+quadratic"
                if quad.summary("validation")["fit_pct_mean"] > lin.summary("validation")["fit_pct_mean"]
                else "linear"
            )
        return pref

    def to_dict(self) -> dict[str, Any]:
        return {
            "rows": self.rows(),
            "delta_aic": self.quadratic.aic - self.linear.aic,
            "delta_bic": self.quadratic.bic - self.linear.bic,
            "preferred": self.preferred(),
            "linear": self.linear.to_dict(),
            "linear+quadratic": self.quadratic.to_dict(),
        }


def compare_damping(
    experiments: Sequence[Experiment],
    model: AxisModel,
    *,
    validate: Sequence[Experiment] = (),
    free: Iterable[str] = DEFAULT_FREE,
    **kwargs: Any,
) -> DampingComparison:
    """Fit with linear and with linear-plus-quadratic damping and compare (AIC, BIC, validation fit)."""
    free = [f for f in free if f != "c2"]
    lin = fit(
        experiments,
        model.replace(**{"body.c2": 0.0}) if model.body.c2 else model,
        free=free,
        validate=validate,
        damping="linear",
        **kwargs,
    )
    # the richer model from two starts: the linear optimum itself (c2 = 0, so it cannot end worse) and a damping split
    quads = [
        fit(
            experiments,
            lin.model,
            free=free,
            validate=validate,
            damping="linear+quadratic",
            split_damping=split,
            **kwargs,
        )
        for split in (False, True)
    ]
    quad = min(quads, key=lambda r: r.ssr)
    return DampingComparison(lin, quad)
