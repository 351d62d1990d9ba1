"""Solver options as validated parameter objects, chosen by keyword (``solver=...``).

Every ``simulate`` in aquarom takes ``solver=`` as one of these frozen, self-validating
objects (a :class:`~aquarom.params.Params`), never as loose ``rtol=``/``atol=`` keywords::

    from aquarom.integrate import Dopri5, ScipyIVP
    simulate(TRIDENT, "rowing", solver=Dopri5(rtol=1e-8))
    simulate(TRIDENT, "rowing", backend="reference", solver=ScipyIVP(method="DOP853", rtol=1e-10))

A short string is accepted where it is unambiguous (``"dopri5"``, ``"rk4"``, ``"euler"``,
``"scipy:DOP853"``) and turned into the default object of that kind by :func:`solver_options`;
the object is what the result's ``info["solver"]`` records (:meth:`SolverOptions.describe`).

The ranges are honest ones: a relative tolerance of 0.5 or 1e-30 is refused at
construction, naming the field, the value and the valid range, before anything runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from ..errors import ParameterError
from ..params import Params, param

__all__ = ["SolverOptions", "Dopri5", "ScipyIVP", "FixedStep", "solver_options", "SCIPY_METHODS"]

#: The :func:`scipy.integrate.solve_ivp` methods :class:`ScipyIVP` accepts.
SCIPY_METHODS: tuple[str, ...] = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")


@dataclass(frozen=True)
class SolverOptions(Params):
    """Base class of the solver option objects. ``kind`` names the integrator family."""

    kind: ClassVar[str] = "solver"

    def describe_solver(self) -> dict[str, Any]:
        """What ``info["solver"]`` records: ``{"name": kind, **fields}``."""
        return {"name": self.label, **self.to_dict()}

    @property
    def label(self) -> str:
        """Short name, e.g. ``"dopri5"``, ``"scipy:DOP853"``, ``"rk4"``."""
        return self.kind


@dataclass(frozen=True)
class Dopri5(SolverOptions):
    """Compiled Dormand-Prince 5(4) with PI step control and dense output.

    Hairer, Norsett & Wanner, *Solving ODEs I*, sections II.4-II.6 (their ``DOPRI5``);
    :mod:`aquarom.integrate.dopri5` is the implementation.
    """

    kind: ClassVar[str] = "dopri5"

    rtol: float = param(1e-6, unit="-", gt=1e-14, lt=0.1, doc="relative tolerance of the step-size control")
    atol: float = param(1e-9, unit="state units", gt=0.0, lt=1.0, doc="absolute tolerance of the step-size control")
    first_step: float = param(0.0, unit="s", ge=0.0, doc="initial step (0 = automatic, Hairer's hinit)")
    max_step: float = param(0.0, unit="s", ge=0.0, doc="largest step (0 = no limit)")
    max_steps: int = param(
        200_000, unit="-", ge=1, le=1e9, integer=True, doc="step budget; exceeding it fails the run (Reason.MAX_STEPS)"
    )
    max_abs: float = param(
        1e6, unit="state units", gt=0.0, doc="a |state| component beyond this fails the run (Reason.BLOW_UP)"
    )


@dataclass(frozen=True)
class ScipyIVP(SolverOptions):
    """:func:`scipy.integrate.solve_ivp` over a model's plain numpy reference implementation.

    Used with ``backend="reference"``: the independent slow path the compiled one is tested against.
    """

    kind: ClassVar[str] = "scipy"

    method: str = param("RK45", choices=SCIPY_METHODS, doc="solve_ivp method")
    rtol: float = param(1e-6, unit="-", gt=1e-14, lt=0.1, doc="relative tolerance")
    atol: float = param(1e-9, unit="state units", gt=0.0, lt=1.0, doc="absolute tolerance")
    first_step: float = param(0.0, unit="s", ge=0.0, doc="initial step (0 = automatic)")
    max_step: float = param(0.0, unit="s", ge=0.0, doc="largest step (0 = no limit)")
    max_abs: float = param(
        1e6, unit="state units", gt=0.0, doc="a |state| component beyond this fails the run (Reason.BLOW_UP)"
    )

    @property
    def label(self) -> str:
        """Short name: ``"scipy:"`` and the method, e.g. ``"scipy:DOP853"``."""
        return f"scipy:{self.method}"

    def ivp_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for :func:`scipy.integrate.solve_ivp`."""
        kw: dict[str, Any] = {"method": self.method, "rtol": self.rtol, "atol": self.atol}
        if self.first_step > 0:
            kw["first_step"] = self.first_step
        if self.max_step > 0:
            kw["max_step"] = self.max_step
        return kw


@dataclass(frozen=True)
class FixedStep(SolverOptions):
    """A fixed-step explicit integrator over each sample period of a sampled-data model.

    ``method`` is ``"rk4"`` (classical Runge-Kutta, 4th order) or ``"euler"`` (forward Euler,
    1st order); ``substeps`` divides each period further. ``max_abs`` bounds the state as
    :class:`Dopri5`'s does (a run beyond it fails with ``Reason.BLOW_UP``).
    """

    kind: ClassVar[str] = "fixed"

    method: str = param("rk4", choices=("rk4", "euler"), doc="the one-step method")
    substeps: int = param(1, unit="-", ge=1, le=10_000, integer=True, doc="steps per sample period")
    max_abs: float = param(
        1e6, unit="state units", gt=0.0, doc="a |state| component beyond this fails the run (Reason.BLOW_UP)"
    )

    @property
    def label(self) -> str:
        """Short name: the method, ``"rk4"`` or ``"euler"``."""
        return self.method


_SHORTHANDS: dict[str, SolverOptions] = {
    "dopri5": Dopri5(),
    "rk4": FixedStep(method="rk4"),
    "euler": FixedStep(method="euler"),
}


def solver_options(
    spec: SolverOptions | str | None,
    *,
    default: SolverOptions,
    allowed: Sequence[type[SolverOptions]] | None = None,
    name: str = "solver",
) -> SolverOptions:
    """The solver options object for ``spec``.

    ``spec`` is an options object (returned as is), ``None`` (``default``), or a shorthand:
    ``"dopri5"``, ``"rk4"``, ``"euler"``, ``"scipy"`` or ``"scipy:METHOD"``. ``allowed`` lists
    the option classes the caller's model supports; anything else raises
    :class:`~aquarom.errors.ParameterError` naming the parameter, the value and the valid choices.
    """
    allowed = tuple(allowed) if allowed is not None else (type(default),)
    if spec is None:
        opts = default
    elif isinstance(spec, SolverOptions):
        opts = spec
    elif isinstance(spec, str):
        key = spec.strip()
        if key in _SHORTHANDS:
            opts = _SHORTHANDS[key]
        elif key == "scipy" or key.startswith("scipy:"):
            method = key.partition(":")[2] or "RK45"
            if method not in SCIPY_METHODS:
                raise ParameterError(
                    f"{name} = {spec!r} is not valid: the scipy method must be one of {', '.join(SCIPY_METHODS)}"
                )
            opts = ScipyIVP(method=method)
        else:
            raise ParameterError(f"{name} = {spec!r} is not valid: must be {_choices(allowed)}")
    else:
        raise ParameterError(f"{name} = {spec!r} is not valid: must be {_choices(allowed)}")
    if not isinstance(opts, allowed):
        raise ParameterError(f"{name} = {opts.label!r} is not supported here: must be {_choices(allowed)}")
    return opts


def _choices(allowed: Sequence[type[SolverOptions]]) -> str:
    names = []
    for cls in allowed:
        if cls is FixedStep:
            names += ["FixedStep(...)", "'rk4'", "'euler'"]
        elif cls is ScipyIVP:
            names += ["ScipyIVP(...)", "'scipy:METHOD'"]
        elif cls is Dopri5:
            names += ["Dopri5(...)", "'dopri5'"]
        else:
            names.append(f"{cls.__name__}(...)")
    return ", ".join(names)
