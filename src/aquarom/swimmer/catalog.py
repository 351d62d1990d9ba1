"""The swimmer family's models, as the family contract sees them (``aquarom.families``).

``swimmer.sc`` (slender cylinders: drag, added mass, PD joints with motor limits) and
``swimmer.pf`` (potential flow, zero momentum), each with a one-stroke example, a run that
fails on purpose (a budget of 5 steps: :attr:`~aquarom.results.Reason.MAX_STEPS`), the same
example through the numpy reference, and a call with an unknown backend.
"""

from __future__ import annotations

from ..contract import ModelSpec
from ..integrate.options import Dopri5, ScipyIVP
from .params import TRIDENT
from .results import SwimResult
from .simulate import simulate

__all__ = ["MODELS"]

_GAIT = {"sc": "rowing", "pf": "sinusoid"}
_DESCRIPTION = {
    "sc": "slender cylinders with drag and added mass, PD joints limited by the motor (dynamics)",
    "pf": "ellipses in a perfect fluid at zero momentum: the shape follows the gait (kinematics)",
}


def _spec(model: str) -> ModelSpec:
    gait = _GAIT[model]

    def example() -> SwimResult:
        return simulate(TRIDENT, gait, model=model, strokes=1)

    def failing() -> SwimResult:
        return simulate(TRIDENT, gait, model=model, strokes=1, solver=Dopri5(max_steps=5))

    def reference() -> SwimResult:
        return simulate(TRIDENT, gait, model=model, strokes=1, backend="reference", solver=ScipyIVP())

    def bad_backend() -> SwimResult:
        return simulate(TRIDENT, gait, model=model, strokes=1, backend="gpu")

    return ModelSpec(
        id=f"swimmer.{model}",
        simulate=simulate,
        example=example,
        failing=failing,
        failing_reason="max_steps",
        reference=reference,
        description=_DESCRIPTION[model],
        extra={"bad_backend": bad_backend},
    )


MODELS: dict[str, ModelSpec] = {spec.id: spec for spec in (_spec("sc"), _spec("pf"))}
