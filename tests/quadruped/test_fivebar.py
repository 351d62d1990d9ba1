"""Five-bar leg kinematics: IK/FK inverses, Jacobian, statics, singularities, errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aquarom.errors import ParameterError, WorkspaceError
from aquarom.quadruped import (
    LEG_PRESETS,
    PAPER_LEG,
    LegGeometry,
    foot_force_from_torques,
    forward_kinematics,
    from_paper_angles,
    home_pose,
    inverse_kinematics,
    jacobian,
    joint_torques,
    leg_pose,
    nearest_reachable,
    paper_printed_ik,
    reachable,
    singularity,
    to_paper_angles,
    workspace,
)

GEOMS = [
    PAPER_LEG,
    LEG_PRESETS["symmetric"],
    PAPER_LEG.replace(knees="out"),
    PAPER_LEG.replace(foot_link=2, foot_angle=0.4),
    PAPER_LEG.replace(crank_length=0.12, coupler_length=0.2, base_length=0.25),
]


def _valid_qs(geom, n=61):
    ws = workspace(geom, n)
    q = np.stack(np.meshgrid(ws.q1, ws.q2, indexing="ij"), axis=-1)
    return q[ws.valid & (ws.margin > 0.05)]


@pytest.mark.parametrize("geom", GEOMS, ids=lambda g: f"{g.knees}-{g.foot_link}-{g.foot_length}-{g.base_length}")
def test_ik_inverts_fk_over_the_workspace_grid(geom):
    q = _valid_qs(geom)
    assert q.shape[0] > 30
    p = forward_kinematics(geom, q)
    q2 = inverse_kinematics(geom, p)
    d = np.angle(np.exp(1j * (q2 - q)))
    assert np.max(np.abs(d)) < 1e-8
    # the link lengths hold at every pose
    pose = leg_pose(geom, q)
    assert np.allclose(np.linalg.norm(pose.B1 - pose.A1, axis=-1), geom.crank_length)
    assert np.allclose(np.linalg.norm(pose.E - pose.B2, axis=-1), geom.coupler_length)
    assert np.allclose(np.linalg.norm(pose.P - pose.E, axis=-1), geom.foot_length)


@settings(max_examples=120, deadline=None)
@given(st.floats(-0.3, 0.5), st.floats(-0.55, 0.2))
def test_fk_inverts_ik_wherever_reachable(x, y):
    p = np.array([x, y])
    if not reachable(PAPER_LEG, p):
        with pytest.raises(WorkspaceError):
            inverse_kinematics(PAPER_LEG, p)
        return
    q = inverse_kinematics(PAPER_LEG, p)
    assert np.all(np.isfinite(q))
    assert np.allclose(forward_kinematics(PAPER_LEG, q), p, atol=1e-10)


@pytest.mark.parametrize("geom", GEOMS[:4], ids=str)
def test_jacobian_matches_finite_differences(geom):
    q = _valid_qs(geom, 31)[::7]
    J = jacobian(geom, q)
    h = 1e-6
    for j in range(2):
        dq = np.zeros(2)
        dq[j] = h
        fd = (forward_kinematics(geom, q + dq) - forward_kinematics(geom, q - dq)) / (2 * h)
        assert np.allclose(J[..., :, j], fd, atol=1e-7, rtol=1e-6)


def test_torques_satisfy_virtual_work_and_invert():
    rng = np.random.default_rng(3)
    q = _valid_qs(PAPER_LEG, 41)[::11]
    F = rng.normal(scale=30.0, size=q.shape)
    tau = joint_torques(PAPER_LEG, q, F)
    # virtual work: tau . dq = F . dP for a small virtual displacement
    dq = rng.normal(scale=1e-6, size=q.shape)
    dP = forward_kinematics(PAPER_LEG, q + dq) - forward_kinematics(PAPER_LEG, q - dq)
    lhs = np.sum(tau * 2 * dq, axis=-1)
    rhs = np.sum(F * dP, axis=-1)
    assert np.allclose(lhs, rhs, rtol=1e-5, atol=1e-12)
    assert np.allclose(foot_force_from_torques(PAPER_LEG, q, tau), F, rtol=1e-8, atol=1e-8)


def test_symmetric_leg_mirror_symmetry():
    g = LEG_PRESETS["symmetric"]
    p = np.array([0.05, -0.17])
    q = inverse_kinematics(g, p)
    qm = inverse_kinematics(g, p * [-1, 1])
    # mirror x -> -x swaps the chains and maps q -> pi - q
    assert np.allclose(np.angle(np.exp(1j * (qm[::-1] - (np.pi - q)))), 0, atol=1e-12)
    tau = joint_torques(g, q, [0.0, -10.0])
    taum = joint_torques(g, qm, [0.0, -10.0])
    assert np.allclose(taum[::-1], -tau, atol=1e-12)


def test_singularities_classified():
    g = LEG_PRESETS["symmetric"]
    L1, L2, h = g.crank_length, g.coupler_length, g.base_length / 2
    # serial: chain 1 stretched, E at distance L1 + L2 from A1 along the leg's lower boundary
    ang = -math.acos(h / (L1 + L2))
    E = np.array([-h, 0.0]) + (L1 + L2) * np.array([math.cos(ang), math.sin(ang)])
    q1 = ang
    # chain 2 reaches E with its knee "in" mode
    d = E - g.joints[1]
    dist = np.linalg.norm(d)
    q2 = math.atan2(d[1], d[0]) - g.knee_signs[1] * math.acos((L1**2 + dist**2 - L2**2) / (2 * L1 * dist))
    s = singularity(g, [q1, q2])
    assert abs(float(s.serial_1)) < 1e-9 and s.kind == "serial"
    with pytest.raises(WorkspaceError, match="singular|outside"):
        inverse_kinematics(g, forward_kinematics(g, [q1, q2]))
    # parallel: couplers aligned -> knees 2 L2 apart: symmetric cranks with |B1B2| = 2 L2
    c = (h - L2) / L1  # B1x = -h + L1 cos q1 = -L2
    qp = math.acos(c)
    s = singularity(g, [-qp, -(math.pi - qp)])
    assert abs(float(s.parallel)) < 1e-9 and s.kind == "parallel"


def test_out_of_workspace_error_names_point_and_nearest():
    target = np.array([-6.8e-4, -1.2e-3])  # Table 3 bias, relative to the base origin O
    with pytest.raises(WorkspaceError) as exc:
        inverse_kinematics(PAPER_LEG, target)
    e = exc.value
    assert "-0.00068" in str(e) and "nearest reachable point" in str(e)
    near = np.asarray(e.nearest)
    assert np.all(np.isfinite(near)) and reachable(PAPER_LEG, near)
    q = inverse_kinematics(PAPER_LEG, near)
    assert np.allclose(forward_kinematics(PAPER_LEG, q), near)
    # nearest really is near: no reachable grid point is markedly closer
    ws = workspace(PAPER_LEG)
    good = ws.P[ws.valid & (ws.margin > 4e-3)]
    assert np.linalg.norm(near - target) <= np.min(np.linalg.norm(good - target, axis=-1)) + 1e-9


def test_far_point_error_and_batch_index():
    pts = np.array([[0.08, -0.43], [2.0, -2.0]])
    with pytest.raises(WorkspaceError, match=r"target 1 of 2"):
        inverse_kinematics(PAPER_LEG, pts)
    assert nearest_reachable(PAPER_LEG, [0.08, -0.43]).tolist() == [0.08, -0.43]


def test_fk_unassemblable_is_an_error():
    with pytest.raises(WorkspaceError, match="cannot be assembled"):
        forward_kinematics(PAPER_LEG, [math.pi, 0.0])  # cranks pointing outwards: knees 0.68 m apart


def test_unphysical_geometry_rejected():
    with pytest.raises(ParameterError, match="cannot close"):
        LegGeometry(base_length=0.7)
    with pytest.raises(ParameterError, match="crank_length"):
        LegGeometry(crank_length=-0.1)
    with pytest.raises(ParameterError, match="knees"):
        LegGeometry(knees="sideways")
    with pytest.raises(ParameterError):
        inverse_kinematics(PAPER_LEG, [np.nan, 0.0])


def test_workspace_contains_home_and_singular_curves():
    ws = workspace(PAPER_LEG)
    assert ws.serial_points.shape[0] > 50 and ws.parallel_points.shape[0] > 50
    home = home_pose(PAPER_LEG)
    assert reachable(PAPER_LEG, home)
    # area from the Jacobian is close to a count of reachable cells on a fine x-y grid
    xs = np.linspace(-0.25, 0.45, 141)
    ys = np.linspace(-0.55, 0.2, 151)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    m = reachable(PAPER_LEG, np.stack([X, Y], axis=-1), tol=0.0)
    area_xy = m.sum() * (xs[1] - xs[0]) * (ys[1] - ys[0])
    assert area_xy == pytest.approx(ws.area(), rel=0.05)


def test_printed_equations_vs_derivation():
    g = LEG_PRESETS["symmetric"]
    rng = np.random.default_rng(0)
    ws = workspace(g, 81)
    pts = ws.P[ws.valid & (ws.margin > 0.05)]
    pts = pts[rng.choice(len(pts), 40, replace=False)]
    q = inverse_kinematics(g, pts)
    corr = paper_printed_ik(pts[:, 0], pts[:, 1], g, variant="corrected")
    assert corr["valid"].all()
    assert np.allclose(np.angle(np.exp(1j * (corr["Q"] - to_paper_angles(q)))), 0, atol=1e-10)
    assert np.allclose(np.angle(np.exp(1j * (from_paper_angles(to_paper_angles(q)) - q))), 0)
    # as printed, "2 +" keeps the acos argument small: angles come out but are not the IK
    pr = paper_printed_ik(pts[:, 0], pts[:, 1], g, variant="printed")
    assert np.max(np.abs(np.angle(np.exp(1j * (pr["alpha"] - corr["alpha"]))))) > 0.1
