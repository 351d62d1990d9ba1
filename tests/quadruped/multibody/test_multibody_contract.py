"""The family contract (tests/test_contract.py) applied to the multibody model's catalog entry directly.

tests/test_contract.py reaches this entry through aquarom.quadruped.catalog once that merges
``aquarom.quadruped.multibody.catalog.MODELS``; these are the same checks, on the spec itself.
"""

from __future__ import annotations

import inspect
import json

import numpy as np
import pytest

pytest.importorskip("mujoco")

from aquarom.contract import BACKENDS
from aquarom.errors import IntegrationError, ParameterError
from aquarom.params import Params
from aquarom.quadruped.multibody.catalog import MODELS
from aquarom.results import INFO_KEYS, Reason, SimResult

HORIZONS = {"duration", "strokes", "cycles"}
IDS = sorted(MODELS)


def test_catalog_lists_the_model():
    assert IDS == ["quadruped.multibody"]
    assert MODELS["quadruped.multibody"].id == "quadruped.multibody"


@pytest.mark.parametrize("model_id", IDS)
def test_signature_shape(model_id):
    sig = inspect.signature(MODELS[model_id].simulate)
    params = list(sig.parameters.values())
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    assert len(positional) == 2, f"simulate(params, input, *, ...): got {[p.name for p in positional]}"
    assert positional[0].name == "params"
    keyword = {p.name for p in params if p.kind is p.KEYWORD_ONLY}
    assert {"solver", "backend"} <= keyword, keyword
    assert keyword & HORIZONS, f"no run length among {sorted(HORIZONS)}"
    assert sig.parameters["backend"].default == "compiled"


@pytest.fixture(scope="module")
def examples():
    return {i: MODELS[i].example() for i in IDS}


@pytest.mark.parametrize("model_id", IDS)
def test_result_contract(model_id, examples):
    r = examples[model_id]
    assert isinstance(r, SimResult)
    assert r.ok, r.message
    assert r.reason is Reason.SUCCESS
    assert r.info["model"] == model_id
    assert set(INFO_KEYS) <= set(r.info), set(INFO_KEYS) - set(r.info)
    assert r.info["backend"] in BACKENDS
    assert isinstance(r.info["solver"], (str, dict))
    assert isinstance(r.params, Params)
    assert r.t.size >= 2 and np.all(np.diff(r.t) > 0)
    for name in r.names:
        assert r.unit(name), f"signal {name!r} of {model_id} has no unit"
        assert r[name].shape[0] == r.t.size


@pytest.mark.parametrize("model_id", IDS)
def test_json_round_trip(model_id, examples):
    r = examples[model_id]
    back = SimResult.from_json_dict(json.loads(r.to_json()))
    assert back.state_names == r.state_names and back.state_units == r.state_units
    np.testing.assert_array_equal(back.t, r.t)
    np.testing.assert_array_equal(back.states, r.states)
    for k in r.outputs:
        np.testing.assert_array_equal(np.asarray(back[k], dtype=float), np.asarray(r[k], dtype=float))
    assert back.params == r.params
    assert back.reason is r.reason and back.status == r.status
    assert back.info["model"] == model_id


@pytest.mark.parametrize("model_id", IDS)
def test_failure_reason(model_id):
    spec = MODELS[model_id]
    assert spec.failing is not None and spec.failing_reason is not None
    r = spec.failing()
    assert isinstance(r, SimResult)
    assert not r.ok and r.status == "failed"
    assert r.reason is Reason.parse(spec.failing_reason)
    assert r.reason.hint and r.reason.hint in r.message, r.message
    with pytest.raises(IntegrationError) as exc:
        r.raise_for_status()
    assert exc.value.reason is r.reason


@pytest.mark.parametrize("model_id", IDS)
def test_reference_backend(model_id, examples):
    spec = MODELS[model_id]
    assert spec.reference is not None and "reference" in spec.backends
    r = spec.reference()
    assert r.ok, r.message
    assert r.info["backend"] == "reference"
    assert r.info["model"] == model_id
    # the same run as the compiled example
    np.testing.assert_allclose(r.states, examples[model_id].states, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("model_id", IDS)
def test_unknown_backend_refused(model_id):
    spec = MODELS[model_id]
    with pytest.raises(ParameterError, match="backend"):
        spec.extra["bad_backend"]()
