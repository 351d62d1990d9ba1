"""Comparing damping laws: linear against linear-plus-quadratic, fitted to the same logs (section VI).

The selection rule (:meth:`DampingComparison.selected`, what ``aquarom aqua fit --damping
compare`` reports and uses): the richer linear+quadratic law is chosen only when it is
*clearly* better, otherwise the simpler linear law is kept:

* on the estimation logs, its BIC (``N ln(SSR/N) + k ln N``) must be lower than the linear
  law's by more than :data:`MIN_BIC_GAIN` (= 2, "positive evidence" on the usual scale
  of Kass and Raftery); and
* when validation logs are given, its mean validation fit must also be higher by more
  than :data:`MIN_VALIDATION_GAIN_PCT` (= 0.1 points of fit %).

A tie (for example ``C2`` fitted to 0, so both laws give the same residuals) therefore
selects the linear law. :meth:`DampingComparison.preferred` applies the same margins to
each criterion on its own (AIC with :data:`MIN_AIC_GAIN`).
"""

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

__all__ = ["DampingComparison", "compare_damping", "MIN_AIC_GAIN", "MIN_BIC_GAIN", "MIN_VALIDATION_GAIN_PCT", "RULE"]

#: The richer law is preferred by AIC only if it lowers AIC by more than this.
MIN_AIC_GAIN: float = 2.0
#: The richer law is preferred by BIC only if it lowers BIC by more than this.
MIN_BIC_GAIN: float = 2.0
#: The richer law is preferred on validation only if it raises the mean validation fit by more than this [% points].
MIN_VALIDATION_GAIN_PCT: float = 0.1
#: The selection rule in words.
RULE: str = (
    f"linear+quadratic only if it lowers BIC by more than {MIN_BIC_GAIN:g} and, with validation logs, raises the "
    f"mean validation fit by more than {MIN_VALIDATION_GAIN_PCT:g} points; otherwise linear (the simpler law wins ties)"
)


@dataclass(frozen=True)
class DampingComparison:
    """Linear against linear-plus-quadratic damping, fitted to the same logs."""

    linear: FitResult
    quadratic: FitResult

    def rows(self) -> list[dict[str, Any]]:
        """One row per damping law: its parameters, cost, AIC, BIC and fit (units as in :meth:`FitResult.to_dict`)."""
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

    def _val_gain(self) -> float | None:
        lin, quad = self.linear, self.quadratic
        if not (lin.validation and quad.validation):
            return None
        return float(quad.summary("validation")["fit_pct_mean"] - lin.summary("validation")["fit_pct_mean"])

    def preferred(self) -> dict[str, str]:
        """The law each criterion prefers, the richer one only beyond its margin (AIC, BIC; validation if given)."""
        lin, quad = self.linear, self.quadratic
        pref = {
            "aic": "linear+quadratic" if quad.aic < lin.aic - MIN_AIC_GAIN else "linear",
            "bic": "linear+quadratic" if quad.bic < lin.bic - MIN_BIC_GAIN else "linear",
        }
        gain = self._val_gain()
        if gain is not None:
            pref["validation"] = "linear+quadratic" if gain > MIN_VALIDATION_GAIN_PCT else "linear"
        return pref

    def selected(self) -> str:
        """The law to use (see the module docstring, :data:`RULE`): linear unless linear+quadratic is clearly better."""
        pref = self.preferred()
        if pref["bic"] != "linear+quadratic":
            return "linear"
        return "linear+quadratic" if pref.get("validation", "linear+quadratic") == "linear+quadratic" else "linear"

    def selected_result(self) -> FitResult:
        """The fit of the :meth:`selected` law."""
        return self.quadratic if self.selected() == "linear+quadratic" else self.linear

    def to_dict(self) -> dict[str, Any]:
        """The comparison as a dict (JSON-ready): rows, AIC and BIC differences, preferences and the selected law."""
        return {
            "rows": self.rows(),
            "delta_aic": self.quadratic.aic - self.linear.aic,
            "delta_bic": self.quadratic.bic - self.linear.bic,
            "preferred": self.preferred(),
            "selected": self.selected(),
            "rule": RULE,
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
    """Fit with linear and with linear-plus-quadratic damping and compare (AIC, BIC, validation fit).

    :meth:`DampingComparison.selected` keeps the simpler linear law unless the richer one
    lowers BIC by more than :data:`MIN_BIC_GAIN` and (with ``validate`` logs) raises the
    mean validation fit by more than :data:`MIN_VALIDATION_GAIN_PCT` points.
    ``kwargs`` go to :func:`~aquarom.aqua.identify.fit`; ``multistart`` applies to the linear
    fit, and the linear+quadratic law is fitted from two starts (the linear optimum and a
    damping split).
    """
    free = [f for f in free if f != "c2"]
    lin = fit(
        experiments,
        model.replace(**{"body.c2": 0.0}) if model.body.c2 else model,
        free=free,
        validate=validate,
        damping="linear",
        **kwargs,
    )
    # the richer model from two starts: the linear optimum itself (c2 = 0, so it cannot end worse; multi-started
    # above) and a damping split; these two are its multi-start
    kw_quad = {**kwargs, "multistart": False}
    quads = [
        fit(
            experiments,
            lin.model,
            free=free,
            validate=validate,
            damping="linear+quadratic",
            split_damping=split,
            **kw_quad,
        )
        for split in (False, True)
    ]
    quad = min(quads, key=lambda r: r.ssr)
    return DampingComparison(lin, quad)
