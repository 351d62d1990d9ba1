"""Chain kinematics, kinetic energy and joint torques of sampled swimmer states (numpy, vectorised).

The post-processing of every run: the link poses, joint torques and kinetic energy that a
:class:`~aquarom.swimmer.SwimResult` carries as outputs are computed here from its states.
The functions take arrays of any leading shape ``(...)``: ``q`` is ``(..., N+2)``
(``x, y, theta`` of the central link, then the joint angles), ``qd`` its rates.

This is a second implementation, written apart from the numpy reference
(:mod:`aquarom.swimmer.reference`, the independent check of the compiled kernels, which walks
the chain link by link): positions and velocities here are cumulative sums over the chain,
for whole trajectories at once. The tests compare the two.
"""

from __future__ import annotations

import functools

import numpy as np

from .params import SwimmerParams

__all__ = [
    "heading_map",
    "link_headings",
    "forward_kinematics",
    "link_velocities",
    "kinetic_energy",
    "chain_outputs",
    "joint_torques",
    "motor_limits",
]


@functools.lru_cache(maxsize=32)
def heading_map(n_links: int, base_link: int) -> np.ndarray:
    """``C`` with ``theta_i = theta_base + (C @ joints)_i``, shape ``(N, N-1)`` (read-only).

    Joint ``j`` joins links ``j`` and ``j+1`` (0-based) and is ``theta_{j+1} - theta_j``: it adds
    to the heading of every link behind it (``j < i``) when they are behind the base, and
    subtracts from the links in front (``i <= j``) when they are in front of it.
    """
    i = np.arange(n_links)[:, None]
    j = np.arange(n_links - 1)[None, :]
    C = np.where((base_link <= j) & (j < i), 1.0, 0.0) - np.where((i <= j) & (j < base_link), 1.0, 0.0)
    C.setflags(write=False)
    return C


def link_headings(q: np.ndarray, params: SwimmerParams) -> np.ndarray:
    """Heading [rad] of every link, shape ``(..., N)``; the same map turns joint rates into link rates.

    Parameters
    ----------
    q:
        Generalised coordinates ``[x, y, theta_b, joint_1 .. joint_{N-1}]``, shape ``(..., N+2)``
        [m, m, rad, rad, ...].
        Given generalised velocities [m/s, rad/s], the result is the link rates [rad/s].
    params:
        The swimmer (number of links, base link).
    """
    q = np.asarray(q, dtype=float)
    return q[..., 2:3] + q[..., 3:] @ heading_map(params.n_links, params.base_link).T


def _chain_offsets(v: np.ndarray, base: int) -> np.ndarray:
    """``O`` with ``O[base] = 0`` and ``O[i] - O[i-1] = v[i-1] + v[i]`` along axis 0 (one row per link):
    the offset of link i's centroid from the base's, in units of half a link."""
    out = np.empty_like(v)
    out[0] = 0.0
    np.cumsum(v[:-1] + v[1:], axis=0, out=out[1:])
    out -= out[base]
    return out


class _Chain:
    """Headings, their cosines and sines, centroids and (given rates) velocities of every link, for
    states ``q`` of any leading shape, computed once; arrays are ``(N, m)``, one row per link."""

    def __init__(self, q: np.ndarray, params: SwimmerParams, qd: np.ndarray | None = None):
        q = np.asarray(q, dtype=float)
        self.lead = q.shape[:-1]
        Q = q.reshape(-1, q.shape[-1]).T
        C = heading_map(params.n_links, params.base_link)
        h, b = 0.5 * params.link_length, params.base_link
        self.th = Q[2] + C @ Q[3:]
        self.c, self.s = np.cos(self.th), np.sin(self.th)
        self.x = Q[0] - h * _chain_offsets(self.c, b)
        self.y = Q[1] - h * _chain_offsets(self.s, b)
        if qd is not None:
            V = np.asarray(qd, dtype=float).reshape(-1, q.shape[-1]).T
            self.om = V[2] + C @ V[3:]
            # d/dt e = omega n, n = (-sin, cos)
            self.vx = V[0] + h * _chain_offsets(self.om * self.s, b)
            self.vy = V[1] - h * _chain_offsets(self.om * self.c, b)

    def out(self, a: np.ndarray) -> np.ndarray:
        """``a`` (one row per link) back in the callers' shape ``(..., N)``."""
        return a.T.reshape(self.lead + (a.shape[0],))


def forward_kinematics(q: np.ndarray, params: SwimmerParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centroid ``x``, ``y`` [m] and heading [rad] of every link, each of shape ``(..., N)``.

    Link ``i`` behind link ``i-1`` (towards the tail) has its centroid half a link behind the
    joint between them along each: ``c_i = c_{i-1} - L/2 (e_{i-1} + e_i)``.

    Parameters
    ----------
    q:
        Generalised coordinates ``[x, y, theta_b, joint_1 .. joint_{N-1}]``, shape ``(..., N+2)``
        [m, m, rad, rad, ...].
    params:
        The swimmer (number of links, base link, link length).
    """
    ch = _Chain(q, params)
    return ch.out(ch.x), ch.out(ch.y), ch.out(ch.th)


def link_velocities(q: np.ndarray, qd: np.ndarray, params: SwimmerParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Centroid velocities ``vx``, ``vy`` [m/s] and angular velocities [rad/s] of every link, ``(..., N)``.

    The time derivative of :func:`forward_kinematics` (``de/dt = omega n``).

    Parameters
    ----------
    q:
        Generalised coordinates ``[x, y, theta_b, joint_1 .. joint_{N-1}]``, shape ``(..., N+2)``
        [m, m, rad, rad, ...].
    qd:
        Generalised velocities, same shape [m/s, m/s, rad/s, rad/s, ...].
    params:
        The swimmer (number of links, base link, link length).
    """
    ch = _Chain(q, params, qd)
    return ch.out(ch.vx), ch.out(ch.vy), ch.out(ch.om)


def _link_inertias(params: SwimmerParams, model: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per link, about its centroid on ``(u, w, omega)``: ``m_u``, ``m_w``, the coupling ``k`` and
    the rotational inertia ``J`` (bodies and added mass; ``k = 0`` unless the added mass of the
    outer links is referred to their inner joint, a point ``a = -+L/2`` along the axis, where
    ``k = m_LL a`` and ``J = I + m_theta_theta + m_LL a^2``)."""
    N, b = params.n_links, params.base_link
    if model == "sc":
        m, inertia = params.link_mass, params.link_inertia
        mu = m + params.per_link("added_mass_axial")
        m_ll = params.per_link("added_mass_transverse")
        mw, it = m + m_ll, inertia + params.added_inertia
    else:
        e = params.pf_ellipse()
        mu, mw, it = (
            e["mass"] + e["added_axial"],
            e["mass"] + e["added_transverse"],
            e["inertia"] + e["added_rotational"],
        )
        m_ll = 0.0
    a = np.zeros(N)
    if model == "sc" and params.added_mass_origin == "inner_joint":
        idx = np.arange(N)
        a = np.where(idx < b, -0.5, np.where(idx > b, 0.5, 0.0)) * params.link_length
    return np.full(N, mu), np.full(N, mw), m_ll * a, it + m_ll * a * a


def kinetic_energy(params: SwimmerParams, q: np.ndarray, qd: np.ndarray, *, model: str = "sc") -> np.ndarray:
    """Kinetic energy of the bodies and the fluid (added mass) [J], shape ``q.shape[:-1]``.

    Parameters
    ----------
    params:
        The swimmer (masses, added masses, geometry).
    q:
        Generalised coordinates ``[x, y, theta_b, joint_1 .. joint_{N-1}]``, shape ``(..., N+2)``
        [m, m, rad, rad, ...].
    qd:
        Generalised velocities, same shape [m/s, m/s, rad/s, rad/s, ...].
    model:
        ``"sc"`` (slender cylinders) or ``"pf"`` (potential-flow ellipses): whose inertias.
    """
    return _kinetic_energy(params, _Chain(q, params, qd), model)


def _kinetic_energy(params: SwimmerParams, ch: _Chain, model: str) -> np.ndarray:
    mu, mw, k, J = (a[:, None] for a in _link_inertias(params, model))
    u = ch.c * ch.vx + ch.s * ch.vy
    w = ch.c * ch.vy - ch.s * ch.vx
    T = 0.5 * np.sum(mu * u * u + mw * w * w + 2.0 * k * w * ch.om + J * ch.om * ch.om, axis=0)
    return T.reshape(ch.lead)


def chain_outputs(
    params: SwimmerParams, q: np.ndarray, qd: np.ndarray | None = None, *, model: str = "sc"
) -> dict[str, np.ndarray]:
    """The link poses ``link_x``, ``link_y`` [m], ``link_theta`` [rad] (``(..., N)``) and, given the
    rates, the ``kinetic_energy`` [J] (``(...)``) of states ``q``: the chain computed once for all of them.

    Parameters
    ----------
    params:
        The swimmer.
    q:
        Generalised coordinates ``[x, y, theta_b, joint_1 .. joint_{N-1}]``, shape ``(..., N+2)``
        [m, m, rad, rad, ...].
    qd:
        Generalised velocities, same shape [m/s, m/s, rad/s, rad/s, ...].
        None: no kinetic energy.
    model:
        ``"sc"`` or ``"pf"``: whose inertias the kinetic energy uses.
    """
    ch = _Chain(q, params, qd)
    out = {"link_x": ch.out(ch.x), "link_y": ch.out(ch.y), "link_theta": ch.out(ch.th)}
    if qd is not None:
        out["kinetic_energy"] = _kinetic_energy(params, ch, model)
    return out


def motor_limits(params: SwimmerParams, rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest torque [N m] the joint motors can give at joint speed ``rate`` [rad/s]."""
    rate = np.asarray(rate, dtype=float)
    ts, wnl = params.stall_torque, params.no_load_speed
    if params.motor_model == "dc":
        return -ts * (1.0 + rate / wnl), ts * (1.0 - rate / wnl)
    if params.motor_model == "symmetric":
        lim = np.maximum(0.0, ts * (1.0 - np.abs(rate) / wnl))
        return -lim, lim
    return np.full(rate.shape, -np.inf), np.full(rate.shape, np.inf)


def joint_torques(
    params: SwimmerParams, angle_desired: np.ndarray, rate_desired: np.ndarray, angle: np.ndarray, rate: np.ndarray
) -> np.ndarray:
    """The PD joint torques [N m] limited by the motor, from desired and actual joint angles [rad] and rates [rad/s].

    Parameters
    ----------
    params:
        The swimmer (PD gains, motor model).
    angle_desired:
        Commanded joint angles [rad].
    rate_desired:
        Commanded joint rates [rad/s].
    angle:
        Joint angles [rad].
    rate:
        Joint rates [rad/s].
    """
    rate = np.asarray(rate, dtype=float)
    tau = -params.stiffness * (np.asarray(angle, dtype=float) - angle_desired) - params.damping * (rate - rate_desired)
    lo, hi = motor_limits(params, rate)
    return np.minimum(np.maximum(tau, lo), hi)
