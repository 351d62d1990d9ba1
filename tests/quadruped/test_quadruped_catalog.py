"""The family's model registry: the joint loop's entry and the hook that merges the multibody catalog."""

from __future__ import annotations

import importlib
import sys
import types

import pytest

from aquarom.contract import ModelSpec
from aquarom.results import Reason

MB = "aquarom.quadruped.multibody.catalog"


def test_joint_entry_runs_as_declared():
    from aquarom.quadruped.catalog import MODELS

    spec = MODELS["quadruped.joint"]
    assert spec.reference is not None and spec.failing is not None and spec.failing_reason is not None
    ok, ref, bad = spec.example(), spec.reference(), spec.failing()
    assert ok.ok and ref.ok and not bad.ok
    assert bad.reason is Reason.parse(spec.failing_reason) is Reason.MOTOR_LIMIT
    assert ok.info["model"] == ref.info["model"] == "quadruped.joint"
    assert abs(ok["q"] - ref["q"]).max() < 1e-8


@pytest.fixture
def reload_catalog():
    import aquarom.quadruped.catalog as cat

    saved = sys.modules.get(MB)
    yield lambda: importlib.reload(cat)
    if saved is None:
        sys.modules.pop(MB, None)
    else:
        sys.modules[MB] = saved
    importlib.reload(cat)


def test_multibody_catalog_is_merged_when_it_exists(reload_catalog):
    fake = types.ModuleType(MB)
    fake.MODELS = {"quadruped.multibody": ModelSpec(id="quadruped.multibody", simulate=print, example=print)}  # type: ignore[attr-defined]
    sys.modules[MB] = fake
    cat = reload_catalog()
    assert set(cat.MODELS) == {"quadruped.joint", "quadruped.multibody"}


def test_a_broken_multibody_catalog_is_not_hidden(reload_catalog):
    class Broken(types.ModuleType):
        def __getattr__(self, name):
            raise ModuleNotFoundError("No module named 'mujoco'", name="mujoco")

    sys.modules[MB] = Broken(MB)
    with pytest.raises(ModuleNotFoundError, match="mujoco"):
        reload_catalog()
