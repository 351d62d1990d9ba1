"""Compiled pieces of the hybrid and Lighthill swimmers (numba): the tabulated added mass and the
Lagrange dynamics ``qdd(q, qd, Q)``.

They live with the other compiled swimmer kernels in :mod:`aquarom.swimmer.kernels.hybrid` (which
reuses the SC kernels' drag code and is covered by their on-disk cache guard,
:func:`aquarom.swimmer.kernels.driver.ensure_current`); this module re-exports them for
:mod:`aquarom.swimmer.hybrid_table` and :mod:`aquarom.swimmer.hybrid`. Imported on first use,
never with :mod:`aquarom.swimmer`. The numpy twins these are tested against:
:func:`aquarom.swimmer.hybrid_table.table_added_mass_numpy` and :func:`aquarom.swimmer.hybrid._dynamics`.
"""

from __future__ import annotations

from .kernels.hybrid import dynamics, hermite_eval

__all__ = ["hermite_eval", "dynamics"]
