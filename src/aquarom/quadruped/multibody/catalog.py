"""The multibody model's entry in the family registry (``aquarom.quadruped.catalog`` merges it).

``MODELS["quadruped.multibody"]`` is what the conformance test (``tests/test_contract.py``)
drives: a short walking run (compiled and reference), a run that fails on purpose (an
explicit-contact step far above its stability limit: refused before stepping,
``step_too_large``), and an unknown backend (refused).
"""

from __future__ import annotations

from ...contract import ModelSpec
from .params import StepOptions
from .results import QuadrupedResult
from .setpoints import gait_from_preset
from .sim import MODEL_ID, simulate

__all__ = ["MODELS"]

#: 0.1 s standing, 0.1 s into the gait's ramp: well under a second compiled, a few seconds as reference
_SHORT = StepOptions(dt=1e-3, log_dt=0.01, settle_time=0.1)


def _example() -> QuadrupedResult:
    return simulate("paper", gait_from_preset("walk_demo"), soil="soft-clay", duration=0.1, solver=_SHORT)


def _reference() -> QuadrupedResult:
    return simulate(
        "paper", gait_from_preset("walk_demo"), soil="soft-clay", duration=0.1, solver=_SHORT, backend="reference"
    )


def _failing() -> QuadrupedResult:
    # the paper's firm mud has c = 1.166e7 N s/m: explicitly, dt must stay below ~1e-8 s
    return simulate(
        "paper",
        gait_from_preset("walk_demo"),
        soil="firm-mud",
        duration=0.1,
        solver=StepOptions(dt=1e-3, contact="explicit"),
    )


def _bad_backend() -> QuadrupedResult:
    return simulate("paper", gait_from_preset("walk_demo"), duration=0.1, backend="fast")


MODELS: dict[str, ModelSpec] = {
    MODEL_ID: ModelSpec(
        id=MODEL_ID,
        simulate=simulate,
        example=_example,
        failing=_failing,
        failing_reason="step_too_large",
        backends=("compiled", "reference"),
        reference=_reference,
        description="Seabed quadruped walking in MuJoCo: closed five-bar legs, the soil law at the feet, PD servos",
        extra={"bad_backend": _bad_backend},
    )
}
