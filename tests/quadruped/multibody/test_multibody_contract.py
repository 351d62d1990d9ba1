"""The multibody model's catalog entry, beyond what the family contract test checks for every model.

``tests/test_contract.py`` runs the contract (signature, result, info keys, units, failure reason,
JSON round trip, reference backend) over every catalog, this one included. Here: the entry is the
quadruped family's, and its reference backend (the same kernels run by the interpreter) gives the
same run as the compiled one, to round-off.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from aquarom.errors import ParameterError
from aquarom.quadruped.catalog import MODELS as FAMILY_MODELS
from aquarom.quadruped.multibody.catalog import MODELS


def test_catalog_lists_the_model_in_its_family():
    assert sorted(MODELS) == ["quadruped.multibody"]
    assert FAMILY_MODELS["quadruped.multibody"] is MODELS["quadruped.multibody"]


def test_reference_backend_is_the_same_run():
    spec = MODELS["quadruped.multibody"]
    compiled, reference = spec.example(), spec.reference()
    assert compiled.ok and reference.ok, (compiled.message, reference.message)
    assert (compiled.info["backend"], reference.info["backend"]) == ("compiled", "reference")
    np.testing.assert_allclose(reference.states, compiled.states, rtol=1e-12, atol=1e-12)


def test_unknown_backend_refused():
    with pytest.raises(ParameterError, match="backend"):
        MODELS["quadruped.multibody"].extra["bad_backend"]()
