"""The potential-flow reconstruction, compiled: the body velocity from zero total momentum."""

from __future__ import annotations

import math

import numpy as np

from ...integrate.numba_settings import kernel
from .chain import dynamics
from .common import gait_eval, ldl_solve, leaf
from .layout import PARAM, SOURCE_ID, SROW


@kernel(contract=True)
def built_from() -> int:
    """The :data:`~aquarom.swimmer.kernels.layout.SOURCE_ID` this module was compiled with."""
    return SOURCE_ID


@leaf
def pf_rhs(
    t: float,
    W: np.ndarray,
    ri: int,
    ro: int,
    P: np.ndarray,
    G: np.ndarray,
    ppk: np.ndarray,
    ppc: np.ndarray,
    tp: float,
    S: np.ndarray,
    M: np.ndarray,
    Lf: np.ndarray,
) -> None:
    """Potential-flow model at zero momentum: ``[x, y, theta]' = -M_gg^-1 M_gr r'(t)``.

    The state is ``[x, y, theta]`` [m, m, rad]; the shape follows the gait exactly.

    Parameters
    ----------
    t, ri, ro, P, G, ppk, ppc, tp, S, M, Lf:
        As for :func:`~.sc.sc_rhs`: time [s], rows of ``W`` [-], the parameters [SI], the gait [SI],
        the piece's time [s], the scratch [SI].
    W:
        The integrator's work array: row ``ri`` holds the state [m, m, rad], row
        ``ro`` receives its time derivative (the same units per s).
    """
    N = int(P[PARAM.n_links])
    S[SROW.q, 0] = W[ri, 0]
    S[SROW.q, 1] = W[ri, 1]
    S[SROW.q, 2] = W[ri, 2]
    S[SROW.qd, 0] = 0.0
    S[SROW.qd, 1] = 0.0
    S[SROW.qd, 2] = 0.0
    for j in range(N - 1):
        th, thd, _ = gait_eval(G, ppk, ppc, j, t, tp)
        S[SROW.q, 3 + j] = th
        S[SROW.qd, 3 + j] = thd
    dynamics(S, M, P, False)
    for r in range(3):
        acc = 0.0
        for j in range(N - 1):
            acc -= M[r, 3 + j] * S[SROW.qd, 3 + j]
        S[SROW.rhs, r] = acc
    ok = ldl_solve(M, Lf, S, SROW.rhs, SROW.qdd, 3)
    for r in range(3):
        W[ro, r] = S[SROW.qdd, r] if ok else math.nan
