"""The family contract (docs/conventions.md), checked over every model of every family.

In the manner of dm_control's suite test over all tasks: the registry
(:mod:`aquarom.families`, each family's ``catalog.MODELS``) is the list, and a model
that is not in it is not part of aquarom. Each check is a property that a model
could break: signature shape, result type and ids, the info keys, a unit for every
signal, a failure that says why (and how to fix it), and a lossless JSON round trip.
"""

from __future__ import annotations

import inspect
import json

import numpy as np
import pytest

from aquarom.contract import BACKENDS
from aquarom.errors import IntegrationError, ParameterError
from aquarom.families import FAMILIES, models
from aquarom.params import PRESET_NAME, Params, PresetRegistry
from aquarom.results import INFO_KEYS, Reason, SimResult

MODELS = models()
IDS = sorted(MODELS)
HORIZONS = {"duration", "strokes", "cycles"}


def test_every_family_has_models():
    for name, fam in FAMILIES.items():
        assert any(i.startswith(name + ".") for i in IDS), f"family {name} lists no model"
        assert fam.package == f"aquarom.{name}"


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
    return {}


def _example(model_id, cache):
    if model_id not in cache:
        cache[model_id] = MODELS[model_id].example()
    return cache[model_id]


@pytest.mark.parametrize("model_id", IDS)
def test_result_contract(model_id, examples):
    r = _example(model_id, examples)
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
    r = _example(model_id, examples)
    back = SimResult.from_json_dict(json.loads(r.to_json()))
    assert back.state_names == r.state_names and back.state_units == r.state_units
    np.testing.assert_array_equal(back.t, r.t)
    np.testing.assert_array_equal(back.states, r.states)
    for k in r.outputs:
        np.testing.assert_array_equal(np.asarray(back[k], dtype=float), np.asarray(r[k], dtype=float))
    assert back.params == r.params
    assert back.reason is r.reason and back.status == r.status
    assert back.info["model"] == model_id


@pytest.mark.parametrize("model_id", [i for i in IDS if MODELS[i].failing is not None])
def test_failure_reason(model_id):
    spec = MODELS[model_id]
    r = spec.failing()
    assert isinstance(r, SimResult)
    assert not r.ok and r.status == "failed"
    assert r.reason is Reason.parse(spec.failing_reason)
    assert r.reason.hint and r.reason.hint in r.message, r.message
    with pytest.raises(IntegrationError) as exc:
        r.raise_for_status()
    assert exc.value.reason is r.reason


def test_every_model_has_a_failing_case():
    missing = [i for i in IDS if MODELS[i].failing is None]
    assert not missing, f"models without a deliberate failure case: {missing}"


@pytest.mark.parametrize("model_id", [i for i in IDS if MODELS[i].reference is not None])
def test_reference_backend(model_id):
    r = MODELS[model_id].reference()
    assert r.ok, r.message
    assert r.info["backend"] == "reference"
    assert r.info["model"] == model_id


@pytest.mark.parametrize("model_id", IDS)
def test_unknown_backend_refused(model_id):
    spec = MODELS[model_id]
    assert "bad_backend" in spec.extra, f"{model_id}: the catalog gives no run with an unknown backend"
    with pytest.raises(ParameterError, match="backend"):
        spec.extra["bad_backend"]()


def _registries():
    import importlib

    found = {}
    for fam in FAMILIES.values():
        mod = importlib.import_module(fam.package)
        for name in dir(mod):
            obj = getattr(mod, name)
            if isinstance(obj, PresetRegistry):
                found[f"{fam.name}.{name}"] = obj
    return found


def test_preset_names_follow_one_scheme():
    regs = _registries()
    assert regs
    for where, reg in regs.items():
        for name in reg.names():
            assert PRESET_NAME.match(name), f"{where}: preset {name!r}"
            assert name.replace("-", "_") in reg  # the snake_case spelling finds it too


# -- the shared argument guards (aquarom.contract) ---------------------------------------------
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf"), "3", True, None])
def test_check_number_refuses_non_finite_and_non_numbers_naming_the_parameter(bad):
    from aquarom.contract import check_number

    with pytest.raises(ParameterError, match=r"^load = .* is not valid: must be a finite number >= 0 N"):
        check_number("load", bad, "N", ge=0)


def test_check_number_ranges_and_pass_through():
    from aquarom.contract import check_number

    assert check_number("x", np.float32(2.5), gt=0, lt=3) == 2.5
    for kw, v in (({"gt": 0}, 0.0), ({"ge": 0}, -1e-300), ({"le": 1}, 1.5), ({"lt": 1}, 1.0)):
        with pytest.raises(ParameterError, match="x = "):
            check_number("x", v, **kw)


def test_check_array_names_the_first_bad_element():
    from aquarom.contract import check_array

    a = check_array("q", [[0.0, 1.0], [2.0, 3.0]], "rad")
    assert a.shape == (2, 2) and a.dtype == float
    with pytest.raises(ParameterError, match=r"q\[1, 0\] = nan rad is not valid: must be finite"):
        check_array("q", [[0.0, 1.0], [float("nan"), 3.0]], "rad")
    with pytest.raises(ParameterError, match=r"load\[1\] = -2.0 N .* >= 0 N"):
        check_array("load", [1.0, -2.0], "N", ge=0)
    with pytest.raises(ParameterError, match="^t = inf s is not valid: must be a finite number$"):
        check_array("t", float("inf"), "s")


def test_check_memory_refuses_above_the_limit_with_the_remedy():
    from aquarom.contract import MEMORY_LIMIT, check_memory

    assert MEMORY_LIMIT == 2 * 1024**3
    assert check_memory(1e6, what="a run", remedy="shorter") == 1e6
    with pytest.raises(
        ParameterError, match=r"a run would record about 7\.28 TiB, more than the limit of 2 GiB per run; run less"
    ):
        check_memory(8e12, what="a run", remedy="run less")
    with pytest.raises(ParameterError):
        check_memory(float("nan"), what="a run", remedy="x")
    with pytest.raises(ParameterError, match="limit of 1 MiB"):
        check_memory(2 * 1024**2, what="a run", remedy="x", limit=1024**2)


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), 0.0, -1.0, "x"])
def test_check_horizon_refuses_naming_the_run_length(bad):
    from aquarom.contract import check_horizon

    with pytest.raises(ParameterError, match=r"^strokes = "):
        check_horizon(strokes=bad, duration=None)
