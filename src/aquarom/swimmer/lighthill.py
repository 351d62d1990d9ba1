r"""Lighthill's large-amplitude elongated-body theory for the N-link robot
(``simulate(..., model="lighthill")``), in plain numpy; the compiled backend integrates the same
equations in the kernels' Dopri5 driver (:mod:`aquarom.swimmer.kernels.hybrid`).

Lighthill (1971), "Large-amplitude elongated-body theory of fish locomotion" (Proc. R. Soc. B 179):
the fluid's lateral momentum per unit length is :math:`m\,w\,n` (:math:`m` the transverse added
mass per unit length, :math:`w` the velocity across the body, :math:`n` the body normal), and
the reactive force on the body is

.. math:: F = -\frac{d}{dt}\int_{tail}^{head} m\,w\,n\,ds
          + \Big[m\,w\big(\tfrac12 w\,\tau - u\,n\big)\Big]_{tail},

the rate of change of the lateral-slice momentum plus the momentum the body sheds into the wake at
the trailing edge (:math:`u`, :math:`w` the tail's velocity along and across the tail link,
:math:`\tau` its forward tangent); the moment is that of the same distribution. Adapted to the
robot (assumptions, stated):

* the body is the chain of rigid links; :math:`m = m_{LL}/L` per unit length, uniform (each link
  carries SC's per-link transverse added mass :math:`m_{LL}`, spread along it), no axial added mass
  (slender body), so each link's fluid inertia is strip theory's :math:`(0, m_{LL}, m_{LL}L^2/12)`
  about its centroid, hydrodynamically decoupled from the others;
* the first term is then exactly the Kirchhoff/Lagrange force of that added mass (the same
  equations as :mod:`aquarom.swimmer.hybrid` with a constant, block-diagonal fluid matrix);
* the wake term acts at the tail end of the last link only: the head sheds nothing (Lighthill's
  pointed-nose assumption, :math:`m = 0` there), and it is applied whatever the sign of :math:`u`;
* SC's resistive quadratic drag (eq. 1) is added, as in Lighthill's own extension and in SC;
* joints: SC's motor-limited PD law.

Energy: the wake force does the power :math:`-\tfrac12 m w_t^2 u_t` (energy left in the wake when
swimming forward); it is integrated with the drag into the state ``drag_dissipation``, so
``net_work = T(t) - T(0) + drag_dissipation`` holds (tested). Momentum: the world impulse of
bodies and added mass changes at exactly the wake force (plus drag) (tested).
"""

from __future__ import annotations

import numpy as np

from .gaits import Gait
from .hybrid import _B, _body_diag, _dynamics
from .params import SwimmerParams
from .reference import _desired, sample_torques

__all__ = [
    "lighthill_added_mass",
    "lighthill_wake_force",
    "lighthill_rhs_reference",
    "lighthill_kinetic_energy",
    "lighthill_impulse",
]


def lighthill_added_mass(params: SwimmerParams, r: np.ndarray | None = None) -> np.ndarray:
    """Strip-theory added mass of the links, ``diag(0, m_LL, m_LL L^2 / 12)`` per link on link-frame
    velocities [kg, kg, kg m^2], ``(3N, 3N)`` (independent of the shape).

    Parameters
    ----------
    params:
        The swimmer (``added_mass_transverse`` under ``coefficient_basis``, link length).
    r:
        Joint angles [rad] (unused: the strips do not interact).
    """
    m = params.per_link("added_mass_transverse")
    L = params.link_length
    return np.diag(np.tile([0.0, m, m * L * L / 12.0], params.n_links))


def lighthill_wake_force(params: SwimmerParams, nu: np.ndarray) -> tuple[np.ndarray, float]:
    """The wake (tail momentum-flux) force on the last link, as link-frame forces on ``nu``'s rows
    ``(F_u, F_w, moment about the centroid)`` [N, N, N m], and the power it takes out [W].

    Parameters
    ----------
    params:
        The swimmer.
    nu:
        Link-frame velocities ``(u_i, w_i, omega_i)`` of every link, shape ``(3N,)`` [m/s, m/s, rad/s].
    """
    N, L = params.n_links, params.link_length
    m = params.per_link("added_mass_transverse") / L
    u, w, om = nu[3 * N - 3], nu[3 * N - 2], nu[3 * N - 1]
    wt = w - 0.5 * L * om  # the tail end is at s = -L/2 on the link axis
    f = np.zeros(3 * N)
    fn = -m * wt * u
    f[3 * N - 3] = 0.5 * m * wt * wt
    f[3 * N - 2] = fn
    f[3 * N - 1] = -0.5 * L * fn
    return f, 0.5 * m * wt * wt * u


def lighthill_rhs_reference(
    t: float, y: np.ndarray, params: SwimmerParams, gait: Gait, t_piece: float | None = None
) -> np.ndarray:
    """The Lighthill vector field: ``y'`` for the SC-shaped state ``y = [q, qd, W+, W, E_fluid]``
    (``E_fluid``: drag dissipation plus the energy shed into the wake).

    Parameters
    ----------
    t:
        Time [s].
    y:
        State ``[q, qd, W+, W, E_fluid]``, length ``2(N+2) + 3`` [m, rad, m/s, rad/s, J].
    params:
        The swimmer.
    gait:
        The commanded gait.
    t_piece:
        Time [s] that selects the gait's smooth piece (default: ``t``).
    """
    N = params.n_links
    n = N + 2
    q, qd = y[:n], y[n : 2 * n]
    th_d, thd_d, _ = _desired(gait, t, N - 1, t if t_piece is None else t_piece)
    tau = sample_torques(params, th_d, thd_d, q[3:], qd[3:])
    Q = np.zeros(n)
    Q[3:] = tau
    qdd, diss = _dynamics(params, q, qd, Q, fluid=lighthill_added_mass, link_forces=lighthill_wake_force)
    p = tau * qd[3:]
    return np.concatenate([qd, qdd, [np.sum(np.maximum(p, 0.0)), np.sum(p), diss]])


def lighthill_kinetic_energy(params: SwimmerParams, q: np.ndarray, qd: np.ndarray) -> float:
    """Kinetic energy of the bodies and their strip added mass [J].

    Parameters
    ----------
    params:
        The swimmer.
    q:
        Generalised coordinates, shape ``(N+2,)`` [m, m, rad, rad, ...].
    qd:
        Generalised velocities, shape ``(N+2,)`` [m/s, m/s, rad/s, rad/s, ...].
    """
    qd = np.asarray(qd, dtype=float)
    return float(0.5 * qd @ _mass(params, np.asarray(q, dtype=float)) @ qd)


def lighthill_impulse(params: SwimmerParams, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """World-frame linear impulse ``[Px, Py]`` of the bodies and their strip added mass [kg m/s].

    Parameters
    ----------
    params:
        The swimmer.
    q:
        Generalised coordinates, shape ``(N+2,)`` [m, m, rad, rad, ...].
    qd:
        Generalised velocities, shape ``(N+2,)`` [m/s, m/s, rad/s, rad/s, ...].
    """
    q = np.asarray(q, dtype=float)
    return (_mass(params, q) @ np.asarray(qd, dtype=float))[:2]


def _mass(params: SwimmerParams, q: np.ndarray) -> np.ndarray:
    B = _B(q, params)
    return B.T @ (np.diag(_body_diag(params)) + lighthill_added_mass(params)) @ B
