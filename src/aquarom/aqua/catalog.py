"""The models of the AQUA family, as the contract's conformance test sees them (``docs/conventions.md``).

One model: ``aqua.axis``, one rotational axis of the robot (the sampled-data chain of the
paper's Fig. 4), simulated by :func:`aquarom.aqua.simulation.simulate`. Importing this
module imports no compiled kernel (that happens on the first compiled run).
"""

from __future__ import annotations

from ..contract import ModelSpec
from ..integrate.options import FixedStep
from ..results import SimResult
from .params import AxisModel, Body, FlipperMoment, preset
from .simulation import MODEL_ID, simulate, step_command

__all__ = ["MODELS", "example", "failing", "reference"]


def example() -> SimResult:
    """A 0.5 s run of the pitch preset: a 50 % step at 0.1 s from rest (compiled backend)."""
    return simulate(preset("pitch"), step_command(50.0, at=0.1), duration=0.5)


def reference() -> SimResult:
    """The :func:`example` run through the plain-Python reference backend."""
    return simulate(preset("pitch"), step_command(50.0, at=0.1), duration=0.5, backend="reference")


def failing() -> SimResult:
    """A run that fails on purpose: no damping and a huge moment offset, so the rate passes ``max_abs``.

    The body accelerates at ``M_off / I = 1e4 rad/s^2`` without damping, so ``|rate|`` reaches
    the solver's ``max_abs = 1e3 rad/s`` after 0.1 s: ``Reason.BLOW_UP``.
    """
    runaway = AxisModel(flipper=FlipperMoment(k1=0.0, m_off=1e4), body=Body(c1=0.0))
    return simulate(runaway, 0.0, duration=0.5, solver=FixedStep(max_abs=1e3))


def _bad_backend() -> SimResult:
    return simulate(preset("pitch"), 50.0, duration=0.1, backend="gpu")


#: The AQUA models by id.
MODELS: dict[str, ModelSpec] = {
    MODEL_ID: ModelSpec(
        id=MODEL_ID,
        simulate=simulate,
        example=example,
        failing=failing,
        failing_reason="blow_up",
        reference=reference,
        description="one rotational axis of AQUA: command filter, flipper moment with torque limit, damped body",
        extra={"bad_backend": _bad_backend},
    )
}
