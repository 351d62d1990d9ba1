"""The production post-processing (vectorised chain kinematics, kinetic energy, motor-limited torques)
against the independent link-by-link numpy reference."""

from __future__ import annotations

import numpy as np
import pytest

from aquarom.swimmer import TRIDENT
from aquarom.swimmer import kinematics as kin
from aquarom.swimmer import reference as ref


def _states(n_links: int, n: int = 50, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    q = rng.normal(0.0, 0.7, (n, n_links + 2))
    qd = rng.normal(0.0, 1.5, (n, n_links + 2))
    return q, qd


@pytest.mark.parametrize("n_links", [2, 3, 4, 5, 8])
def test_positions_and_velocities_match_the_reference(n_links):
    p = TRIDENT.replace(n_links=n_links)
    q, qd = _states(n_links)
    for got, want in zip(kin.forward_kinematics(q, p), ref.forward_kinematics(q, p)):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-15)
    for got, want in zip(kin.link_velocities(q, qd, p), ref.link_velocities(q, qd, p)):
        np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-14)
    # velocities are the time derivative of the positions (central difference along qd)
    h = 1e-6
    xp, yp, _ = kin.forward_kinematics(q + h * qd, p)
    xm, ym, _ = kin.forward_kinematics(q - h * qd, p)
    vx, vy, _ = kin.link_velocities(q, qd, p)
    np.testing.assert_allclose((xp - xm) / (2 * h), vx, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose((yp - ym) / (2 * h), vy, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize(
    "params, model",
    [
        (TRIDENT, "sc"),
        (TRIDENT.replace(n_links=4, coefficient_basis="per_link"), "sc"),
        (TRIDENT.replace(added_mass_origin="inner_joint"), "sc"),
        (TRIDENT.replace(n_links=5, added_mass_origin="inner_joint"), "sc"),
        (TRIDENT, "pf"),
    ],
)
def test_kinetic_energy_matches_the_reference(params, model):
    q, qd = _states(params.n_links, seed=1)
    T = kin.kinetic_energy(params, q, qd, model=model)
    np.testing.assert_allclose(T, ref.kinetic_energy(params, q, qd, model=model), rtol=1e-12)
    assert np.all(T > 0)


@pytest.mark.parametrize("motor", ["dc", "symmetric", "none"])
def test_joint_torques_match_the_reference(motor):
    p = TRIDENT.replace(motor_model=motor)
    rng = np.random.default_rng(2)
    th_d, thd_d, phi, phid = (rng.normal(0.0, s, (200, 2)) for s in (0.5, 3.0, 0.5, 30.0))
    tau = kin.joint_torques(p, th_d, thd_d, phi, phid)
    np.testing.assert_allclose(tau, ref.sample_torques(p, th_d, thd_d, phi, phid), rtol=0, atol=1e-15)
    lo, hi = kin.motor_limits(p, phid)
    assert np.all(lo <= tau) and np.all(tau <= hi)
    if motor != "none":
        assert np.any(tau == hi) and np.any(tau == lo)  # the limit is reached in this sample


def test_heading_map_is_read_only_and_shared():
    C = kin.heading_map(3, 1)
    np.testing.assert_array_equal(C, [[-1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    assert C is kin.heading_map(3, 1) and not C.flags.writeable
