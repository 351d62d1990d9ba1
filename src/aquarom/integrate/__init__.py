"""Integrators, kept apart from the models.

A model is a pure vector field ``rhs(t, x, u, params)`` (or, for sampled-data
models such as AQUA's, a pure one-step update); a gait or controller supplies
``u``; the integrator is chosen by keyword (``solver=...``) and recorded in the
result's ``info``.
"""

from __future__ import annotations

from .options import SCIPY_METHODS, Dopri5, FixedStep, ScipyIVP, SolverOptions, solver_options

__all__: list[str] = ["dopri5", "SolverOptions", "Dopri5", "ScipyIVP", "FixedStep", "solver_options", "SCIPY_METHODS"]


def __getattr__(name: str):
    # lazy: importing aquarom.integrate must not import numba
    if name == "dopri5":
        import importlib

        return importlib.import_module(f"{__name__}.dopri5")
    raise AttributeError(f"module 'aquarom.integrate' has no attribute {name!r}")
