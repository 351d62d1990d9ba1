"""The damping-law selection rule: the simpler linear law wins ties; the richer one needs a stated margin."""

from __future__ import annotations

import dataclasses

import pytest

from aquarom.aqua.identify import fit
from aquarom.aqua.identify.damping import (
    MIN_BIC_GAIN,
    MIN_VALIDATION_GAIN_PCT,
    RULE,
    DampingComparison,
)
from aquarom.aqua.params import preset

from ..conftest import make_experiment


@pytest.fixture(scope="module")
def base():
    m = preset("pitch")
    r = fit(
        [make_experiment(m, 51, 100.0, duration=4.0)],
        m,
        free=("c1", "k1"),
        validate=[make_experiment(m, 52, 50.0, duration=4.0)],
        multistart=False,
    )
    return r


def _richer(r, d_bic, d_val=0.0, d_aic=None):
    val = tuple(dataclasses.replace(v, fit_pct=v.fit_pct + d_val) for v in r.validation)
    return dataclasses.replace(
        r,
        damping="linear+quadratic",
        bic=r.bic + d_bic,
        aic=r.aic + (d_bic if d_aic is None else d_aic),
        validation=val,
    )


def test_a_tie_selects_the_simpler_law(base):
    # the richer law "better" by 1e-7 everywhere (the reported bug): linear is kept
    comp = DampingComparison(base, _richer(base, -1e-7, +1e-7))
    assert comp.preferred() == {"aic": "linear", "bic": "linear", "validation": "linear"}
    assert comp.selected() == "linear" and comp.selected_result() is base
    assert comp.to_dict()["selected"] == "linear" and comp.to_dict()["rule"] == RULE


def test_the_richer_law_needs_both_margins(base):
    clear = DampingComparison(base, _richer(base, -10.0, +1.0))
    assert clear.selected() == "linear+quadratic" and clear.selected_result() is clear.quadratic
    # just inside each margin: not enough
    assert DampingComparison(base, _richer(base, -0.99 * MIN_BIC_GAIN, +1.0)).selected() == "linear"
    assert DampingComparison(base, _richer(base, -10.0, 0.99 * MIN_VALIDATION_GAIN_PCT)).selected() == "linear"
    # a clear BIC gain that validation contradicts: linear
    assert DampingComparison(base, _richer(base, -10.0, -1.0)).selected() == "linear"


def test_without_validation_bic_decides(base):
    no_val = dataclasses.replace(base, validation=())
    comp = DampingComparison(no_val, _richer(no_val, -10.0))
    assert "validation" not in comp.preferred() and comp.selected() == "linear+quadratic"
    assert DampingComparison(no_val, _richer(no_val, -1.0)).selected() == "linear"
