"""Gaits: the paper's formulas, breakpoints, conventions, user trajectories, the compiled twin, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from aquarom.errors import ParameterError
from aquarom.swimmer import GAITS, BuehlerGait, JointTrajectory, SinusoidGait
from aquarom.swimmer.kernels import common as compiled
from aquarom.swimmer.kernels import driver
from aquarom.swimmer.simulate import _gait_tables

DEG = math.pi / 180


def test_presets_are_valid_gaits_with_sources():
    for name in ("sinusoid", "rowing", "biased-sinusoid", "limping-turn", "z-turn"):
        info = GAITS.info(name)
        assert info.source and "trident" in info.source
        g = GAITS[name]
        g.check_joints(2)
        assert g.period > 0
    rowing = GAITS["rowing"]
    assert rowing.theta_offset == pytest.approx(9 * DEG) and rowing.theta_max == pytest.approx(39 * DEG)
    assert rowing.period == 1.38 and rowing.duty == 0.22  # Table I; "duty=0.22%" read as 22 %


def test_sinusoid_is_the_papers_formula():
    g = SinusoidGait(theta_offset=0.1, theta_max=0.4, period=1.3, phase=0.7)
    t = np.linspace(0, 3, 31)
    th, thd, thdd = g.evaluate(t, 2)
    w = 2 * math.pi / 1.3
    np.testing.assert_allclose(th[:, 0], 0.1 + 0.4 * np.sin(w * t))
    np.testing.assert_allclose(th[:, 1], 0.1 + 0.4 * np.sin(w * t + 0.7))  # phi added to the rear joint
    np.testing.assert_allclose(thd[:, 1], 0.4 * w * np.cos(w * t + 0.7))
    np.testing.assert_allclose(thdd[:, 0], -w * w * (th[:, 0] - 0.1), atol=1e-12)
    mir = g.replace(mapping="mirrored").evaluate(t, 2)[0]
    np.testing.assert_allclose(mir[:, 1], -th[:, 1])
    np.testing.assert_allclose(mir[:, 0], th[:, 0])


def test_buehler_clock_power_and_recovery():
    g = BuehlerGait(theta_offset=0.2, theta_max=0.8, period=2.0, duty=0.25)
    T, d = 2.0, 0.25
    t = np.array([0.0, 0.25, 0.5, 1.0, 1.5, 2.0, 2.5])
    th, thd, _ = g.evaluate(t, 2)
    # power stroke theta_O -> theta_max in duty*T, then linear recovery back
    expect = [0.2, 0.5, 0.8, 0.8 - 0.6 * 0.5 / 1.5, 0.8 - 0.6 * 1.0 / 1.5, 0.2, 0.8]
    np.testing.assert_allclose(th[:, 0], expect, atol=1e-12)
    assert thd[1, 0] == pytest.approx(0.6 / (d * T)) and thd[3, 0] == pytest.approx(-0.6 / ((1 - d) * T))
    # corners of both joints: every stroke start and end of power stroke, inside (0, t_end)
    np.testing.assert_allclose(g.breakpoints(5.0, 2), [0.5, 2.0, 2.5, 4.0, 4.5])


def test_phase_and_joint_scale_and_mirror():
    g = BuehlerGait(theta_offset=0.0, theta_max=1.0, period=1.0, duty=0.5, phase=math.pi / 2, joint_scale=(1.0, 0.5))
    t = np.linspace(0, 2, 41)
    th = g.evaluate(t, 2)[0]
    base = BuehlerGait(theta_offset=0.0, theta_max=1.0, period=1.0, duty=0.5).evaluate(t + 0.25, 2)[0]
    np.testing.assert_allclose(th[:, 1], 0.5 * base[:, 0], atol=1e-12)  # a quarter period ahead, half stroke
    np.testing.assert_allclose(g.mirrored().evaluate(t, 2)[0], -th, atol=1e-15)
    assert np.isclose(g.max_abs_angle(2), 1.0)


def test_compiled_gait_equals_numpy():
    rng = np.random.default_rng(3)
    gaits = [GAITS[n] for n in ("sinusoid", "rowing", "limping-turn", "z-turn", "biased-sinusoid")]
    gaits.append(
        JointTrajectory.from_function(
            lambda t: [0.3 * math.sin(2 * math.pi * t), 0.2 * math.cos(2 * math.pi * t)], period=1.0
        )
    )
    gaits.append(
        JointTrajectory.from_samples(
            [0, 0.3, 0.8, 1.0], [[0, 0], [0.2, -0.1], [0.5, 0.3], [0, 0]], interpolation="linear", periodic=True
        )
    )
    G, ppk, ppc = _gait_tables(gaits, 2)
    t = np.sort(rng.uniform(0, 4, 50))
    for i, g in enumerate(gaits):
        want = g.evaluate(t, 2)
        for k, tk in enumerate(t):
            for j in range(2):
                got = compiled.gait_eval(G[i], ppk[i], ppc[i], j, tk, tk)
                np.testing.assert_allclose(got, [want[0][k, j], want[1][k, j], want[2][k, j]], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(
            driver.gait_breakpoints(G[i], ppk[i], 4.0), g.breakpoints(4.0, 2), rtol=0, atol=1e-12
        )


def test_trajectory_from_function_and_samples():
    f = lambda t: [0.4 * math.sin(2 * math.pi * t / 1.5), 0.25 * math.sin(2 * math.pi * t / 1.5 + 1.0)]  # noqa: E731
    tr = JointTrajectory.from_function(f, period=1.5)
    t = np.linspace(0, 4.5, 97)
    th, thd, _ = tr.evaluate(t, 2)
    exact = np.array([f(x) for x in t])
    assert np.max(np.abs(th - exact)) < 1e-7  # periodic cubic spline, 256 samples per period
    assert np.max(np.abs(thd[:, 0] - 0.4 * 2 * math.pi / 1.5 * np.cos(2 * math.pi * t / 1.5))) < 1e-5
    lin = JointTrajectory.from_samples([0, 1, 2], [[0, 0], [0.5, -0.5], [0.2, 0.1]], interpolation="linear")
    np.testing.assert_allclose(lin.evaluate([0.5, 1.5], 2)[0], [[0.25, -0.25], [0.35, -0.2]])
    np.testing.assert_allclose(lin.breakpoints(2.0, 2), [1.0])
    assert lin.period == 2.0 and not lin.smooth and tr.smooth


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: SinusoidGait(theta_offset=50 * DEG, theta_max=45 * DEG), "joint range of 90 deg"),
        (lambda: BuehlerGait(theta_max=95 * DEG), "theta_max"),
        (lambda: BuehlerGait(duty=0.0), "duty"),
        (lambda: BuehlerGait(duty=1.0), "duty"),
        (lambda: SinusoidGait(period=0.0), "period"),
        (lambda: SinusoidGait(period=-1.0), "period"),
        (lambda: BuehlerGait(theta_offset=float("nan")), "theta_offset"),
        (lambda: JointTrajectory.from_samples([0, 1], [[0, 0], [2.0, 0]]), "beyond the robot's joint range"),
        (lambda: JointTrajectory.from_samples([0, 1], [[0, 0], [float("nan"), 0]]), "not a finite number"),
        (lambda: JointTrajectory.from_samples([0, 1, 1], [[0, 0], [0, 0], [0, 0]]), "strictly increasing"),
        (lambda: JointTrajectory.from_samples([0.5, 1], [[0, 0], [0, 0]]), "start at 0"),
        (lambda: JointTrajectory.from_samples([0, 1], [[0, 0], [0.1, 0]], periodic=True), "last sample must equal"),
        (lambda: JointTrajectory.from_function(lambda t: [0, 0], period=0.0), "period"),
    ],
)
def test_bad_gaits_are_refused_naming_the_parameter(make, match):
    with pytest.raises(ParameterError, match=match):
        make()


def test_joint_count_mismatch():
    with pytest.raises(ParameterError, match="joint_scale has 3 entries"):
        BuehlerGait(joint_scale=(1.0, 1.0, 1.0)).joint_table(2)
    with pytest.raises(ParameterError, match="2 joint columns"):
        JointTrajectory.from_samples([0, 1], [[0, 0], [0.1, 0.1]]).joint_table(3)
