"""Seabed contact laws: static penetration, stick-slip friction, kernel vs numpy, bearing."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from aquarom.errors import ParameterError, PhysicalLimitWarning
from aquarom.quadruped.soil import (
    FIRM_MUD,
    SOIL_PRESETS,
    SoilParams,
    bearing_capacity_sand,
    bearing_limit,
    check_bearing,
    contact_force_py,
    contact_kernel,
    friction_coefficient,
    friction_force,
    friction_force_1d,
    halfspace_stiffness,
    normal_force,
    sphere_plane_force,
    static_penetration,
)

CLAY = SOIL_PRESETS["soft-clay"]


@pytest.mark.parametrize("law", ["linear", "nonlinear"])
def test_mass_settles_at_static_penetration(law):
    soil = CLAY.replace(
        force_law=law,
        exponent=1.5,
        stiffness=CLAY.stiffness if law == "linear" else 2e7,
        damping=150.0,
        damping_mode="both",
    )
    m, W = 1.0, 47.175

    def rhs(t, s):
        x, v = s
        return [v, (W - float(normal_force(x, v, soil))) / m]

    sol = solve_ivp(rhs, (0, 2.0), [0.0, 0.0], method="LSODA", rtol=1e-9, atol=1e-12)
    x_end = sol.y[0, -1]
    assert x_end == pytest.approx(static_penetration(W, soil), rel=1e-5)
    if law == "linear":
        assert x_end == pytest.approx(W / soil.stiffness, rel=1e-5)
    else:
        assert x_end == pytest.approx((W / soil.stiffness) ** (1 / 1.5), rel=1e-5)


def test_damping_only_while_pressing_in():
    x = 1e-3
    f_in = normal_force(x, 0.01, CLAY)
    f_out = normal_force(x, -0.01, CLAY)
    assert f_in == pytest.approx(CLAY.stiffness * x + CLAY.damping * 0.01)
    assert f_out == pytest.approx(CLAY.stiffness * x)
    both = CLAY.replace(damping_mode="both")
    assert normal_force(x, -0.01, both) == pytest.approx(max(0.0, CLAY.stiffness * x - CLAY.damping * 0.01))
    assert normal_force(-1e-3, 5.0, CLAY) == 0.0  # out of contact
    assert np.all(normal_force(1e-6, np.linspace(-100, 100, 11), both) >= 0)  # never pulls


def test_nonlinear_damping_starts_at_zero():
    s = CLAY.replace(force_law="nonlinear")
    f = normal_force(np.array([1e-9, 1e-7, s.full_damping_depth, 2 * s.full_damping_depth]), 1.0, s)
    assert f[0] < 1e-3 * s.damping  # no jump on touch-down
    assert f[2] == pytest.approx(s.stiffness * s.full_damping_depth**s.exponent + s.damping)


@pytest.mark.parametrize("ratio", [0.5, 0.9, 0.99])
def test_friction_sticks_below_static_limit(ratio):
    soil = FIRM_MUD
    N, m = 47.175, 0.2
    F = ratio * soil.mu_static * N

    def rhs(t, s):
        return [(F + float(friction_force_1d(s[0], N, soil))) / m]

    sol = solve_ivp(rhs, (0, 0.05), [0.0], method="LSODA", rtol=1e-10, atol=1e-14)
    v_end = sol.y[0, -1]
    assert v_end <= soil.velocity_threshold  # stuck (creeps below the threshold)
    assert v_end == pytest.approx(ratio * soil.velocity_threshold, rel=1e-4)
    assert -friction_force_1d(v_end, N, soil) == pytest.approx(F, rel=1e-4)  # friction balances F


def test_friction_slides_above_static_limit_at_kinetic_level():
    soil = FIRM_MUD
    N, m = 47.175, 0.2
    F = 1.05 * soil.mu_static * N

    def rhs(t, s):
        return [(F + float(friction_force_1d(s[0], N, soil))) / m]

    sol = solve_ivp(rhs, (0, 0.05), [0.0], method="LSODA", rtol=1e-10, atol=1e-14)
    v_end = sol.y[0, -1]
    assert v_end > soil.transition_ratio * soil.velocity_threshold
    assert -friction_force_1d(v_end, N, soil) == pytest.approx(soil.mu_kinetic * N, rel=1e-12)
    # accelerates at (F - mu_k N)/m once sliding
    assert v_end == pytest.approx((F - soil.mu_kinetic * N) / m * 0.05, rel=0.05)


def test_friction_law_shape_and_direction():
    s = FIRM_MUD
    v = np.array([0.0, 0.5e-3, 1e-3, 1.25e-3, 1.5e-3, 1.0])
    mu = friction_coefficient(v, s)
    assert mu.tolist() == pytest.approx([0.0, 0.505, 1.01, 0.815, 0.62, 0.62])
    ft = friction_force(np.array([[3e-3, -4e-3]]), 10.0, s)
    assert np.allclose(ft, -0.62 * 10.0 * np.array([[0.6, -0.8]]))
    f = sphere_plane_force(np.array([0.0, 0.0, 0.02]), np.array([0.01, 0.0, -0.1]), s)
    assert f[0] < 0 and f[1] == 0 and f[2] > 0


def test_kernel_matches_numpy_laws():
    rng = np.random.default_rng(1)
    kern = contact_kernel()
    for soil in [FIRM_MUD, CLAY.replace(force_law="nonlinear"), CLAY.replace(damping_mode="both")]:
        args = soil.kernel_args()
        for _ in range(200):
            pen = rng.uniform(-2e-3, 5e-3)
            rate = rng.normal(scale=0.02)
            vt = rng.normal(scale=2e-3, size=2)
            fn, f1, f2 = kern(pen, rate, vt[0], vt[1], *args)
            fn_np = float(normal_force(pen, rate, soil))
            ft_np = friction_force(vt[None], fn_np, soil)[0]
            assert fn == pytest.approx(fn_np, rel=1e-12, abs=1e-12)
            assert [f1, f2] == pytest.approx(ft_np.tolist(), rel=1e-12, abs=1e-12)
            assert contact_force_py(pen, rate, vt[0], vt[1], *args) == pytest.approx((fn, f1, f2))


def test_bearing_limit_and_warning():
    assert bearing_limit(7.6e-4, 34.47e3) == pytest.approx(26.1972)
    with pytest.warns(PhysicalLimitWarning, match="exceeds the bearing limit"):
        r = check_bearing([10.0, 47.175], FIRM_MUD)
    assert r == pytest.approx(47.175 / 26.1972)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert check_bearing(20.0, FIRM_MUD) < 1


def test_literature_formulas():
    # Terzaghi/Vesic at phi = 30 deg: N_q = 18.40, N_gamma = 22.40
    q = bearing_capacity_sand(math.radians(30), 10e3, 1.0)
    assert q == pytest.approx(0.3 * 10e3 * 22.40, rel=2e-3)
    assert halfspace_stiffness(1e6, 0.5, 0.1) == pytest.approx(4 * (1e6 / 3) * 0.1 / 0.5)
    for name in SOIL_PRESETS:
        info = SOIL_PRESETS.info(name)
        assert name == "firm-mud" or "LITERATURE PRESET" in info.source


def test_bad_soil_parameters():
    with pytest.raises(ParameterError, match="stiffness = -1"):
        SoilParams(stiffness=-1.0)
    with pytest.raises(ParameterError, match="damping"):
        FIRM_MUD.replace(damping=-5.0)
    with pytest.raises(ParameterError, match="mu_static = 0.3 is below mu_kinetic = 0.62"):
        FIRM_MUD.replace(mu_static=0.3)
    with pytest.raises(ParameterError, match="velocity_threshold"):
        FIRM_MUD.replace(velocity_threshold=0.0)


def test_kernel_parameters_are_declared_once_and_read_by_name():
    import inspect

    from aquarom.integrate.numba_settings import JIT_OPTIONS
    from aquarom.quadruped.soil import ContactArgs

    args = CLAY.replace(force_law="nonlinear", damping_mode="both").kernel_args()
    assert isinstance(args, ContactArgs)
    # the kernel's signature names its soil parameters exactly as ContactArgs does, in the same order
    names = list(inspect.signature(contact_force_py).parameters)[4:]
    assert names == list(ContactArgs._fields)
    assert (args.k, args.e, args.law, args.damp) == (CLAY.stiffness, CLAY.exponent, 1.0, 1.0)
    # compiled with the one numba policy: no fastmath (NaN and inf must survive)
    opts = contact_kernel().targetoptions
    assert opts["fastmath"] is False and opts["error_model"] == JIT_OPTIONS["error_model"]
