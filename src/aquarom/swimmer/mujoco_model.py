"""The Trident swimmer in MuJoCo's ellipsoid fluid model (``model="mujoco"``).

:func:`build_mjcf` writes the robot of a :class:`~aquarom.swimmer.SwimmerParams` as MJCF: the
central link on a planar base (slide ``x``, slide ``y``, hinge ``theta``), the other links a chain
of hinges (axis ``+z`` behind the central link, ``-z`` in front, so that every hinge angle is the
swimmer's joint angle ``theta_{j+1} - theta_j``), each link a body with the params' mass and
centroidal inertia (``<inertial>``; the geoms carry no mass) and one ellipsoid geom with
``fluidshape="ellipsoid"`` and the five ``fluidcoef`` of :class:`MujocoFluid`. The joints are
aquarom's PD with the DC-motor envelope, exactly and natively: the envelope
``-tau_S (1 + w/w_nl) <= tau <= tau_S (1 - w/w_nl)`` is ``clip(tau_PD + c w, -tau_S, tau_S) - c w``
with ``c = tau_S / w_nl`` [N m s/rad], so each joint has a general actuator with affine bias
``k ctrl - k q - (b - c) q'`` (``ctrl = q_d + (b/k) q_d'`` [rad], open loop, sampled at each step's
midpoint), ``forcerange = +-tau_S``, and a passive joint damping ``c``. ``motor_model="none"``
drops the clip and the damping; ``"symmetric"`` (a limit that depends on ``|w|``) is refused.

MuJoCo's ellipsoid model (``docs: computation/fluid``), per geom with semi-axes ``s`` and the
local velocity ``v``, ``omega``: blunt drag ``-rho C_blunt A_proj |v| v``, slender drag
``-rho C_slender (A_max - A_proj) |v| v``, angular drag ``-rho |m| omega`` with
``m_i = omega_i (C_ang I_i + C_slender (I_max - I_i))``, ``I_i = 8/15 pi s_i max(s_j, s_k)^4``,
Kutta lift ``C_K rho A_proj cos(alpha) (n x v) x v``, Magnus lift ``C_M rho V omega x v``, the
viscous (Stokes) terms from ``viscosity`` (0 here: Table I's drag is quadratic), and the added
mass of the ellipsoid in potential flow -- of which only the velocity-product (Kirchhoff) part
``(m_A v) x omega`` is applied, not ``-m_A v'`` (MuJoCo issue #3452). :class:`MujocoFluid`'s
``added_mass`` picks what to do about it: ``"fluid"`` (MuJoCo as is), ``"inertia"`` (the
ellipsoid's added mass moved into the bodies' inertia, the fluid model's virtual mass zeroed, as
:mod:`aquarom.quadruped.multibody.hydro` does: isotropic, the mean of the two in-plane
translational values, the rotational one added to the inertia about ``z``), ``"none"``.

The link ellipsoid (semi-axes along the link, across it in the plane, vertical) is by default the
one whose MuJoCo added mass is Table I's per-link added mass (:func:`fluid_ellipsoid`, fitted in
log space; the axial added mass of a slender body cannot be reached, see
:func:`ellipsoid_added_mass`). :meth:`MujocoFluid.from_params` maps the SC drag coefficients onto
``C_blunt`` (transverse) and ``C_slender`` (axial) exactly along the principal directions; the
two models still differ for oblique motion (MuJoCo's drag is ``|v| v`` with one projected area,
the SC model's is per component). :func:`fit_fluidcoef` fits the coefficients to the SC model or to
a recording, :func:`added_mass_effect` measures what the missing added-mass acceleration does.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..params import Params, param
from ..results import Reason
from .gaits import GAITS, Gait, as_gait
from .params import TRIDENT, SwimmerParams

__all__ = [
    "MujocoFluid",
    "FluidFit",
    "FLUIDCOEF_NAMES",
    "MUJOCO_DEFAULT_FLUIDCOEF",
    "build_mjcf",
    "build_model",
    "fluid_ellipsoid",
    "ellipsoid_added_mass",
    "simulate_mujoco",
    "fit_fluidcoef",
    "fit_targets",
    "export_mjcf",
    "added_mass_effect",
    "same_added_mass_params",
    "FIT_GAITS",
    "FIT_QUANTITIES",
    "SC_FIT_FLUIDCOEF",
]

#: the five ``fluidcoef`` entries, in MuJoCo's order
FLUIDCOEF_NAMES: tuple[str, ...] = ("blunt", "slender", "angular", "kutta", "magnus")
#: MuJoCo's own default ``fluidcoef``
MUJOCO_DEFAULT_FLUIDCOEF: tuple[float, ...] = (0.5, 0.25, 1.5, 1.0, 1.0)

#: ``fluidcoef`` fitted to the SC model of :data:`~aquarom.swimmer.TRIDENT` (``added_mass="fluid"``, the
#: link ellipsoid of :func:`fluid_ellipsoid`, :data:`FIT_GAITS`, 3 strokes each, 2 ms steps): the output of
#: ``fit_fluidcoef(TRIDENT, "sc", strokes=3, fluid=MujocoFluid.from_params(TRIDENT, kutta=1.0,
#: timestep=2e-3))`` (cost 160 -> 58, in 107 s on the shared machine), kept so that the report need not refit
SC_FIT_FLUIDCOEF: tuple[float, ...] = (2.565, 0.2265, 0.5334, 2.596, 0.0052)


@dataclass(frozen=True)
class MujocoFluid(Params):
    """The fluid of the MuJoCo model: ``fluidcoef``, the link ellipsoid, the added-mass treatment, the step.

    The semi-axes 0 (default) mean :func:`fluid_ellipsoid` of the swimmer (the ellipsoid with
    Table I's added mass).
    """

    blunt: float = param(0.5, unit="-", ge=0, doc="C_blunt, blunt drag coefficient (fluidcoef[0])")
    slender: float = param(0.25, unit="-", ge=0, doc="C_slender, slender drag coefficient (fluidcoef[1])")
    angular: float = param(1.5, unit="-", ge=0, doc="C_ang, angular drag coefficient (fluidcoef[2])")
    kutta: float = param(1.0, unit="-", ge=0, doc="C_K, Kutta lift coefficient (fluidcoef[3])")
    magnus: float = param(1.0, unit="-", ge=0, doc="C_M, Magnus lift coefficient (fluidcoef[4])")
    semi_length: float = param(0.0, unit="m", ge=0, doc="ellipsoid semi-axis along the link (0: derived)")
    semi_width: float = param(0.0, unit="m", ge=0, doc="ellipsoid semi-axis across the link, in the plane (0: derived)")
    semi_height: float = param(0.0, unit="m", ge=0, doc="ellipsoid semi-axis out of the plane (0: derived)")
    added_mass: str = param(
        "fluid",
        choices=("fluid", "inertia", "none"),
        doc="MuJoCo's fluid added mass as is ('fluid'), moved into the bodies' inertia, or none",
    )
    timestep: float = param(1e-3, unit="s", gt=0, le=0.02, doc="MuJoCo time step")
    integrator: str = param(
        "implicitfast", choices=("implicitfast", "implicit", "RK4", "Euler"), doc="MuJoCo integrator"
    )

    def __check_init__(self) -> None:
        axes = (self.semi_length, self.semi_width, self.semi_height)
        if any(a > 0 for a in axes) and not all(a > 0 for a in axes):
            raise ParameterError(
                f"MujocoFluid semi-axes = {axes}: give all three (> 0 m) or none (0: derived from the swimmer)"
            )

    @property
    def fluidcoef(self) -> tuple[float, float, float, float, float]:
        """The five coefficients in MuJoCo's order (blunt, slender, angular, Kutta, Magnus) [-]."""
        return (self.blunt, self.slender, self.angular, self.kutta, self.magnus)

    def with_fluidcoef(self, coef: Sequence[float]) -> MujocoFluid:
        """A copy with the five coefficients ``coef`` [-] (MuJoCo's order)."""
        c = [float(v) for v in coef]
        if len(c) != 5:
            raise ParameterError(f"fluidcoef = {list(coef)!r} must be 5 numbers ({', '.join(FLUIDCOEF_NAMES)})")
        return self.replace(**dict(zip(FLUIDCOEF_NAMES, c)))

    def semi_axes(self, params: SwimmerParams) -> tuple[float, float, float]:
        """The link ellipsoid's semi-axes (along, across, vertical) [m] for ``params``."""
        if self.semi_length > 0:
            return (self.semi_length, self.semi_width, self.semi_height)
        return fluid_ellipsoid(params)

    @classmethod
    def from_params(cls, params: SwimmerParams = TRIDENT, **fields: Any) -> MujocoFluid:
        """The coefficients that give the SC model's per-link drag along and across a translating link.

        Across (``A_proj = A_max = pi a c``): ``C_dL = rho C_blunt pi a c``; along
        (``A_proj = pi b c``): ``C_df = rho pi c (C_blunt b + C_slender (a - b))``; angular drag,
        Kutta and Magnus lift 0 (the SC model has none). ``fields`` [their units] set other fields.
        """
        base = cls(**{k: v for k, v in fields.items() if k not in FLUIDCOEF_NAMES})
        a, b, c = base.semi_axes(params)
        rho = params.water_density
        if not (a >= c >= b):
            raise ParameterError(
                f"MujocoFluid.from_params needs semi-axes along >= vertical >= across, got {(a, b, c)} m"
            )
        blunt = params.per_link("drag_transverse") / (rho * math.pi * a * c)
        slender = max(0.0, (params.per_link("drag_axial") / (rho * math.pi * c) - blunt * b) / (a - b))
        coef = {"blunt": blunt, "slender": slender, "angular": 0.0, "kutta": 0.0, "magnus": 0.0}
        coef.update({k: v for k, v in fields.items() if k in FLUIDCOEF_NAMES})
        return base.replace(**coef)


# ---------------------------------------------------------------------------------------------
# MJCF
# ---------------------------------------------------------------------------------------------


def _f(x: float) -> str:
    return f"{x:.12g}"


def _check_params(params: Any) -> SwimmerParams:
    if not isinstance(params, SwimmerParams):
        raise ParameterError(f"params must be a SwimmerParams, got {type(params).__name__}")
    if params.motor_model == "symmetric":
        raise ParameterError(
            "SwimmerParams.motor_model = 'symmetric' has no MuJoCo equivalent (its limit depends on |w|); "
            "use 'dc' (exact: a clipped affine actuator plus joint damping) or 'none'"
        )
    return params


def _check_fluid(fluid: Any, params: SwimmerParams) -> MujocoFluid:
    if fluid is None:
        return MujocoFluid.from_params(params)
    if not isinstance(fluid, MujocoFluid):
        raise ParameterError(f"fluid must be a MujocoFluid, got {type(fluid).__name__}")
    return fluid


def build_mjcf(params: SwimmerParams = TRIDENT, fluid: MujocoFluid | None = None, *, gravity: bool = False) -> str:
    """The MJCF text of the swimmer in MuJoCo's ellipsoid fluid model (see the module docstring).

    Parameters
    ----------
    params:
        The swimmer (links, joints, motor, water density).
    fluid:
        The fluid (default :meth:`MujocoFluid.from_params` of ``params``).
    gravity:
        Write ``gravity = (0, 0, -g)`` with every body's weight compensated (``gravcomp``,
        neutral buoyancy) instead of no gravity (the motion is planar either way).
    """
    params = _check_params(params)
    fluid = _check_fluid(fluid, params)
    a, b, c = fluid.semi_axes(params)
    N, base, L = params.n_links, params.base_link, params.link_length
    m = params.link_mass
    izz = params.link_inertia
    am = ellipsoid_added_mass(params, (a, b, c)) if fluid.added_mass == "inertia" else None
    if am is not None:
        m = m + 0.5 * (am["axial"] + am["transverse"])
        izz = izz + am["rotational"]
    # a link's out-of-plane inertias: those of a thin rod of the same mass (they play no part)
    ixx = max(1e-9, 0.5 * izz * 1e-2)
    iyy = izz
    k, bd = params.stiffness, params.damping
    limited = params.motor_model == "dc"
    cdamp = params.stall_torque / params.no_load_speed if limited else 0.0
    fluid_attr = f'fluidshape="ellipsoid" fluidcoef="{" ".join(map(_f, fluid.fluidcoef))}"'
    grav = f"0 0 {-params.gravity:.12g}" if gravity else "0 0 0"
    gc = ' gravcomp="1"' if gravity else ""

    def body(i: int, indent: str, sign: float, pos: float) -> str:
        """Link ``i`` (0-based from the head; its frame at its joint with its parent, ``pos`` [m]
        along the parent's axis) and the links beyond it, away from the base."""
        off = sign * 0.5 * L
        j = i if sign > 0 else i - 1  # the joint between link i and its parent (0-based)
        axis = "0 0 -1" if sign > 0 else "0 0 1"
        out = [f'{indent}<body name="link_{i + 1}" pos="{_f(pos)} 0 0"{gc}>']
        out.append(
            f'{indent}  <joint name="joint_{j + 1}" type="hinge" axis="{axis}" damping="{_f(cdamp)}" '
            f'limited="false" armature="0"/>'
        )
        out.append(
            f'{indent}  <inertial pos="{_f(off)} 0 0" mass="{_f(m)}" diaginertia="{_f(ixx)} {_f(iyy)} {_f(izz)}"/>'
        )
        out.append(
            f'{indent}  <geom name="link_{i + 1}" type="ellipsoid" pos="{_f(off)} 0 0" size="{_f(a)} {_f(b)} {_f(c)}" '
            f'contype="0" conaffinity="0" mass="0" {fluid_attr}/>'
        )
        nxt = i - 1 if sign > 0 else i + 1
        if 0 <= nxt < N:
            out.append(body(nxt, indent + "  ", sign, 2 * off))  # the child's frame: this link's far end
        out.append(f"{indent}</body>")
        return "\n".join(out)

    lines = [
        f'<mujoco model="swimmer-{N}-link">',
        '  <compiler angle="radian" autolimits="true"/>',
        f'  <option timestep="{_f(fluid.timestep)}" integrator="{fluid.integrator}" '
        f'density="{_f(params.water_density)}" viscosity="0" gravity="{grav}"/>',
        "  <worldbody>",
        f'    <body name="link_{base + 1}" pos="0 0 0"{gc}>',
        '      <joint name="x" type="slide" axis="1 0 0" limited="false"/>',
        '      <joint name="y" type="slide" axis="0 1 0" limited="false"/>',
        '      <joint name="theta" type="hinge" axis="0 0 1" limited="false"/>',
        f'      <inertial pos="0 0 0" mass="{_f(m)}" diaginertia="{_f(ixx)} {_f(iyy)} {_f(izz)}"/>',
        f'      <geom name="link_{base + 1}" type="ellipsoid" size="{_f(a)} {_f(b)} {_f(c)}" '
        f'contype="0" conaffinity="0" mass="0" {fluid_attr}/>',
    ]
    if base - 1 >= 0:
        lines.append(body(base - 1, "      ", +1.0, 0.5 * L))
    if base + 1 < N:
        lines.append(body(base + 1, "      ", -1.0, -0.5 * L))
    lines += ["    </body>", "  </worldbody>", "  <actuator>"]
    for j in range(N - 1):
        fr = (
            f' forcelimited="true" forcerange="{_f(-params.stall_torque)} {_f(params.stall_torque)}"' if limited else ""
        )
        lines.append(
            f'    <general name="motor_{j + 1}" joint="joint_{j + 1}" gainprm="{_f(k)}" '
            f'biastype="affine" biasprm="0 {_f(-k)} {_f(-(bd - cdamp))}" ctrllimited="false"{fr}/>'
        )
    lines += ["  </actuator>", "</mujoco>", ""]
    return "\n".join(lines)


@functools.lru_cache(maxsize=64)
def _compiled(xml: str, strip: bool) -> Any:
    import mujoco

    model = mujoco.MjModel.from_xml_string(xml)
    if strip:
        fl = np.asarray(model.geom_fluid).reshape(int(model.ngeom), -1)
        fl[:, 6:12] = 0.0
        model.geom_fluid[:] = fl.reshape(model.geom_fluid.shape)
    return model


def build_model(params: SwimmerParams = TRIDENT, fluid: MujocoFluid | None = None) -> Any:
    """The compiled ``mujoco.MjModel`` of :func:`build_mjcf` (with ``added_mass="inertia"`` or
    ``"none"`` the fluid model's virtual mass and inertia zeroed: ``geom_fluid[:, 6:12]``).

    Parameters
    ----------
    params:
        The swimmer.
    fluid:
        The fluid (default :meth:`MujocoFluid.from_params`).
    """
    params = _check_params(params)
    fluid = _check_fluid(fluid, params)
    return _compiled(build_mjcf(params, fluid), fluid.added_mass != "fluid")


def ellipsoid_added_mass(params: SwimmerParams, semi_axes: Sequence[float]) -> dict[str, float]:
    """MuJoCo's potential-flow added mass of one link ellipsoid: ``axial``, ``transverse`` [kg]
    (along and across the link, in the plane) and ``rotational`` [kg m^2] (about the vertical).

    Read from the compiled model (``rho * geom_fluid[6:12]``: MuJoCo's virtual mass and inertia).

    Parameters
    ----------
    params:
        The swimmer (water density).
    semi_axes:
        The ellipsoid's semi-axes along, across (in the plane) and vertical [m].
    """
    a, b, c = (float(v) for v in semi_axes)
    return _added_mass_cached(a, b, c, float(params.water_density))


@functools.lru_cache(maxsize=256)
def _added_mass_cached(a: float, b: float, c: float, rho: float) -> dict[str, float]:
    import mujoco

    xml = (
        f'<mujoco><option density="{_f(rho)}"/><worldbody><body><freejoint/>'
        f'<geom type="ellipsoid" size="{_f(a)} {_f(b)} {_f(c)}" fluidshape="ellipsoid"/>'
        "</body></worldbody></mujoco>"
    )
    fl = np.asarray(mujoco.MjModel.from_xml_string(xml).geom_fluid).reshape(-1)
    return {"axial": rho * fl[6], "transverse": rho * fl[7], "rotational": rho * fl[11]}


@functools.lru_cache(maxsize=16)
def fluid_ellipsoid(params: SwimmerParams = TRIDENT) -> tuple[float, float, float]:
    """The link ellipsoid (semi-axes along, across, vertical [m]) whose MuJoCo added mass across the
    link and about the vertical is Table I's per-link ``m_LL`` and ``m_theta_theta``.

    The semi-axis across the link is half the link width; the other two are solved for (least
    squares on the logs, the semi-axis along the link within 0.25 to 1 link length, the vertical one
    within half the width and a link length). A thin ellipsoid's axial added mass is small (Table
    I's ``m_ff`` cannot be reached with it); :func:`ellipsoid_added_mass` of the result gives what
    the MuJoCo model has.

    Parameters
    ----------
    params:
        The swimmer (link length, added masses, water density).
    """
    from scipy.optimize import least_squares

    L = params.link_length
    target = np.log(
        [
            max(params.per_link("added_mass_axial"), 1e-9),
            max(params.per_link("added_mass_transverse"), 1e-9),
            max(params.added_inertia, 1e-12),
        ]
    )
    w = 0.5 * params.link_width

    def axes(z: np.ndarray) -> tuple[float, float, float]:
        a = float(np.exp(z[0]))
        c = float(np.exp(z[1]))
        return a, min(w, c), c

    def res(z: np.ndarray) -> np.ndarray:
        am = ellipsoid_added_mass(params, axes(z))
        return np.log([am["transverse"], am["rotational"]]) - target[1:]

    lo = [math.log(0.25 * L), math.log(w)]
    hi = [math.log(L), math.log(L)]
    z0 = np.array([math.log(0.5 * L), math.log(0.4 * L)])
    sol = least_squares(res, np.clip(z0, lo, hi), bounds=(lo, hi), xtol=1e-10, ftol=1e-10)
    a, b, c = axes(sol.x)
    return (a, b, c)


# ---------------------------------------------------------------------------------------------
# simulation
# ---------------------------------------------------------------------------------------------


@dataclass
class _Layout:
    qpos: np.ndarray  # addresses of x, y, theta, joint_1.. in qpos
    qvel: np.ndarray


def _layout(model: Any, n_links: int) -> _Layout:
    names = ["x", "y", "theta", *[f"joint_{j + 1}" for j in range(n_links - 1)]]
    qp = np.array([int(model.joint(n).qposadr[0]) for n in names])
    qv = np.array([int(model.joint(n).dofadr[0]) for n in names])
    return _Layout(qp, qv)


def simulate_mujoco(
    params: SwimmerParams = TRIDENT,
    gait: Gait | str | Any = "rowing",
    *,
    fluid: MujocoFluid | None = None,
    strokes: int | None = None,
    duration: float | None = None,
    samples_per_stroke: int = 100,
    max_abs: float = 1e6,
) -> Any:
    """Run the swimmer in MuJoCo from rest (joints at the gait's initial angles) and return a
    :class:`~aquarom.swimmer.SwimResult` with the SC model's state layout and metrics.

    The state columns: the central link's ``x, y, theta``, the joint angles, their rates, and
    the integrated positive joint work, net joint work and fluid dissipation (the power of
    MuJoCo's ``qfrc_fluid``; its added-mass velocity terms do no work) [m, rad, m/s, rad/s, J].

    Parameters
    ----------
    params:
        The swimmer.
    gait:
        A gait or a preset name of :data:`~aquarom.swimmer.GAITS`.
    fluid:
        The fluid (default :meth:`MujocoFluid.from_params` of ``params``).
    strokes, duration:
        Whole strokes or a time [s] (default 10 strokes); at most one.
    samples_per_stroke:
        Output samples per stroke [-] (at least 2).
    max_abs:
        A state entry beyond this ends the run as :attr:`~aquarom.results.Reason.BLOW_UP` [SI].
    """
    S = _sim()

    params = _check_params(params)
    fluid = _check_fluid(fluid, params)
    sps = S._check_samples(samples_per_stroke)
    if not (isinstance(max_abs, (int, float)) and max_abs > 0):
        raise ParameterError(f"max_abs = {max_abs!r} must be a number > 0")
    params, g = S._resolve(params, gait)
    t_end, count = S._horizon(strokes, duration, g.period)
    S._check_size("sc", params, strokes, duration, count, sps)
    S._check_coverage(g, t_end)
    it = S._Item(params, g, t_end, count, S._n_out(count, sps))
    run = _run(params, g, fluid, it.t_end, it.n_out, max_abs)
    t, Y, reason, message, t_reached, nsteps, seconds = run
    bp = g.breakpoints(it.t_end, params.n_joints)
    info = S._info(
        "mujoco",
        g,
        it,
        sps,
        _Solver(fluid),
        "mujoco",
        bp,
        t_reached=t_reached,
        nfev=nsteps,
        seconds=seconds,
        fluid={f: getattr(fluid, f) for f in _fluid_fields()},
        semi_axes=list(fluid.semi_axes(params)),
    )
    if reason is not Reason.SUCCESS:
        return S._result(params, g, "mujoco", it, t, Y, reason, message, {}, info)
    from .reference import reference_metrics

    mets = reference_metrics(params, g, "sc", t, Y, bp, it.strokes, sps)
    return S._result(params, g, "mujoco", it, t, Y, reason, "", mets, info)


def _sim() -> Any:
    """The module :mod:`aquarom.swimmer.simulate` (its name is shadowed by the function in the package)."""
    import importlib

    return importlib.import_module("aquarom.swimmer.simulate")


def _fluid_fields() -> tuple[str, ...]:
    import dataclasses

    return tuple(f.name for f in dataclasses.fields(MujocoFluid))


@dataclass(frozen=True)
class _Solver:
    fluid: MujocoFluid

    def describe_solver(self) -> dict[str, Any]:
        return {"name": "mujoco", "integrator": self.fluid.integrator, "timestep": self.fluid.timestep}


def _run(
    params: SwimmerParams, g: Gait, fluid: MujocoFluid, t_end: float, n_out: int, max_abs: float
) -> tuple[np.ndarray, np.ndarray, Reason, str, float, int, float]:
    import mujoco

    model = build_model(params, fluid)
    data = mujoco.MjData(model)
    N = params.n_links
    nj = N - 1
    n = N + 2
    lay = _layout(model, N)
    dt = float(model.opt.timestep)
    nsteps = max(1, int(math.ceil(t_end / dt - 1e-9)))
    # the commands at each step's midpoint (the piece of the step), open loop
    tm = (np.arange(nsteps) + 0.5) * dt
    th_d, thd_d, _ = g.evaluate(np.minimum(tm, t_end), nj)
    k = params.stiffness
    ctrl = th_d + (params.damping / k) * thd_d if k > 0 else np.zeros_like(th_d)
    if k == 0:
        raise ParameterError("SwimmerParams.stiffness = 0: the MuJoCo model needs a PD stiffness > 0 N m/rad")
    th0, _, _ = g.evaluate(np.array([0.0]), nj, t_piece=np.array([min(1e-9, t_end)]))
    data.qpos[lay.qpos[3:]] = th0[0]
    mujoco.mj_forward(model, data)
    t_out = np.linspace(0.0, t_end, n_out)
    t_out[-1] = t_end
    Y = np.full((n_out, 2 * n + 3), np.nan)
    ext = np.zeros(3)  # W+, W, E_drag
    cdamp = params.stall_torque / params.no_load_speed if params.motor_model == "dc" else 0.0
    qv_j = lay.qvel[3:]
    split = fluid.integrator != "RK4"

    def state(e: np.ndarray) -> np.ndarray:
        return np.concatenate([data.qpos[lay.qpos], data.qvel[lay.qvel], e])

    Y[0] = state(ext)
    prev = Y[0].copy()
    t_prev = 0.0
    iout = 1
    reason, message = Reason.SUCCESS, ""
    t0 = time.perf_counter()
    step = 0
    for step in range(nsteps):
        data.ctrl[:] = ctrl[step]
        if split:
            mujoco.mj_step1(model, data)  # positions, velocities, forces of the current state
        else:
            mujoco.mj_forward(model, data)
        w = data.qvel[qv_j]
        tau = data.actuator_force - cdamp * w
        p = tau * w
        ext[0] += dt * float(np.sum(np.maximum(p, 0.0)))
        ext[1] += dt * float(np.sum(p))
        ext[2] -= dt * float(data.qfrc_fluid @ data.qvel)
        if split:
            mujoco.mj_step2(model, data)
        else:  # mj_step1/mj_step2 would run RK4 as Euler
            mujoco.mj_step(model, data)
        t_now = (step + 1) * dt
        cur = state(ext)
        if not np.all(np.isfinite(cur)):
            reason, message = Reason.NON_FINITE, f"MuJoCo's state became non-finite at t = {t_now:.6g} s"
            break
        if np.max(np.abs(cur)) > max_abs:
            reason = Reason.BLOW_UP
            message = f"state blew up (|y| exceeded max_abs = {max_abs:g}) at t = {t_now:.6g} s"
            break
        while iout < n_out and t_out[iout] <= t_now + 1e-12:
            s = (t_out[iout] - t_prev) / dt
            Y[iout] = prev + s * (cur - prev)
            iout += 1
        prev, t_prev = cur, t_now
    seconds = time.perf_counter() - t0
    t_reached = t_prev
    if reason is not Reason.SUCCESS:
        return t_out[:iout], Y[:iout], reason, message, t_reached, step + 1, seconds
    while iout < n_out:  # the last sample at t_end (within one step)
        Y[iout] = prev
        iout += 1
    return t_out, Y, reason, message, t_end, nsteps, seconds


# ---------------------------------------------------------------------------------------------
# fitting the coefficients
# ---------------------------------------------------------------------------------------------

#: the gait presets the SC fit uses by default (a sideways rower, an undulator, two turns)
FIT_GAITS: tuple[str, ...] = ("rowing", "sinusoid", "limping-turn", "z-turn")
#: the quantities each gait contributes to the SC fit, with the scale each residual is divided by
FIT_QUANTITIES: dict[str, float] = {
    "forward_speed_m_s": 0.01,
    "lateral_speed_m_s": 0.01,
    "turn_per_stroke_rad": 0.01,
    "rms_torque_n_m": 0.02,
}


def _quantities(res: Any) -> np.ndarray:
    """forward speed, lateral speed [m/s], turn per stroke [rad], RMS joint torque [N m] of a run."""
    m = res.metrics
    T = float(m["duration_s"])
    tau = np.asarray(res.outputs["joint_torque"])
    return np.array(
        [
            m["forward_displacement_m"] / T,
            m["lateral_displacement_m"] / T,
            m["heading_change_per_stroke_rad"],
            float(np.sqrt(np.mean(tau**2))),
        ]
    )


def fit_targets(
    params: SwimmerParams = TRIDENT,
    gaits: Sequence[Gait | str] = FIT_GAITS,
    *,
    strokes: int = 3,
    model: str = "sc",
    fluid: MujocoFluid | None = None,
) -> np.ndarray:
    """The fit quantities (:data:`FIT_QUANTITIES`, one row per gait) of a model over ``gaits``.

    Parameters
    ----------
    params:
        The swimmer.
    gaits:
        Gaits or preset names.
    strokes:
        Strokes per run [-], from rest.
    model:
        ``"sc"`` (or another model of :func:`~aquarom.swimmer.simulate`) or ``"mujoco"`` (then with ``fluid``).
    fluid:
        The MuJoCo fluid (``model="mujoco"`` only).
    """
    from .simulate import simulate as _simulate

    rows = []
    for g in gaits:
        if model == "mujoco":
            r = simulate_mujoco(params, g, fluid=fluid, strokes=strokes)
        else:
            r = _simulate(params, g, model=model, strokes=strokes)
        r.raise_for_status()
        rows.append(_quantities(r))
    return np.array(rows)


@dataclass(frozen=True)
class FluidFit:
    """The result of :func:`fit_fluidcoef`.

    Attributes
    ----------
    fluid:
        The fitted :class:`MujocoFluid`.
    fitted:
        Names of the coefficients that were fitted.
    target, achieved:
        What was matched and what the fitted model gives (same shape; for the SC fit one row per
        gait, columns :data:`FIT_QUANTITIES`; for a recording, the mean stroke's forward, lateral
        [m] and yaw [rad] profiles).
    cost:
        Half the sum of squared scaled residuals at the optimum [-].
    initial_cost:
        The same at the start [-].
    nfev:
        Model evaluations [-].
    info:
        What was fitted to (target kind, gaits, strokes).
    """

    fluid: MujocoFluid
    fitted: tuple[str, ...]
    target: np.ndarray
    achieved: np.ndarray
    cost: float
    initial_cost: float
    nfev: int
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def fluidcoef(self) -> tuple[float, float, float, float, float]:
        """The fitted five coefficients (MuJoCo's order) [-]."""
        return self.fluid.fluidcoef

    def to_dict(self) -> dict[str, Any]:
        """The fit as a JSON-ready dict."""
        return {
            "fluidcoef": dict(zip(FLUIDCOEF_NAMES, self.fluidcoef)),
            "fitted": list(self.fitted),
            "semi_axes_m": [self.fluid.semi_length, self.fluid.semi_width, self.fluid.semi_height],
            "added_mass": self.fluid.added_mass,
            "cost": self.cost,
            "initial_cost": self.initial_cost,
            "nfev": self.nfev,
            "target": np.asarray(self.target).tolist(),
            "achieved": np.asarray(self.achieved).tolist(),
            "info": self.info,
        }


def _check_fitted(fit: Sequence[str]) -> tuple[str, ...]:
    names = tuple(fit)
    bad = [n for n in names if n not in FLUIDCOEF_NAMES]
    if bad or not names or len(set(names)) != len(names):
        raise ParameterError(f"fit = {list(fit)!r} must name distinct coefficients among {', '.join(FLUIDCOEF_NAMES)}")
    return names


def _least_squares(
    residual: Any, base: MujocoFluid, names: tuple[str, ...], upper: float, max_nfev: int
) -> tuple[MujocoFluid, float, float, int]:
    from scipy.optimize import least_squares

    x0 = np.array([getattr(base, n) for n in names], dtype=float)
    x0 = np.clip(x0, 0.0, upper)

    def fluid_of(x: np.ndarray) -> MujocoFluid:
        return base.replace(**{n: float(v) for n, v in zip(names, np.clip(x, 0.0, upper))})

    r0 = residual(fluid_of(x0))
    sol = least_squares(
        lambda x: residual(fluid_of(x)),
        x0,
        bounds=(np.zeros(len(names)), np.full(len(names), upper)),
        diff_step=1e-3,
        x_scale=np.maximum(np.abs(x0), 0.1),
        max_nfev=max_nfev,
        xtol=1e-6,
        ftol=1e-8,
    )
    return fluid_of(sol.x), float(sol.cost), 0.5 * float(r0 @ r0), int(sol.nfev) + 1


def _pin_axes(params: SwimmerParams, fluid: MujocoFluid) -> MujocoFluid:
    a, b, c = fluid.semi_axes(params)
    return fluid.replace(semi_length=a, semi_width=b, semi_height=c)


def fit_fluidcoef(
    params: SwimmerParams = TRIDENT,
    target: Any = "sc",
    *,
    gaits: Sequence[Gait | str] = FIT_GAITS,
    strokes: int = 3,
    fluid: MujocoFluid | None = None,
    fit: Sequence[str] = FLUIDCOEF_NAMES,
    upper: float = 20.0,
    max_nfev: int = 60,
    t0: float | None = None,
    phase_points: int = 51,
) -> FluidFit:
    """Fit the ``fluidcoef`` of the MuJoCo model (scipy least squares) to a model or to a recording.

    ``target="sc"`` (or another model name of :func:`~aquarom.swimmer.simulate`): match, over
    ``gaits`` run ``strokes`` strokes from rest, the forward and lateral speed, the turn per stroke
    and the RMS joint torque (:data:`FIT_QUANTITIES`, each residual divided by its scale there).
    ``target`` an array of that shape: match it (e.g. :func:`fit_targets` of a MuJoCo model).
    ``target`` a :class:`~aquarom.swimmer.workbench.mocap.Recording`: match the recording's mean
    stroke (forward, lateral displacement [m] scaled by 1 cm, yaw [rad] by 0.01 rad; cut by
    :func:`~aquarom.swimmer.workbench.mocap.segment_strokes` with the gait clock from ``t0``, the
    same cut as :func:`~aquarom.swimmer.workbench.compare.compare_recording`) for the one gait
    ``gaits[0]`` run as many strokes as the recording holds.

    Parameters
    ----------
    params:
        The swimmer.
    target:
        A model name, an array ``(len(gaits), 4)``, or a recording.
    gaits:
        Gaits or preset names (a recording: its one gait).
    strokes:
        Strokes per run [-] (model targets).
    fluid:
        The starting point and the fixed fields (default :meth:`MujocoFluid.from_params` with the
        Kutta lift 1, MuJoCo's default: the drag of an ellipsoid is along its velocity, so the
        lift carries all the drag anisotropy that propels the swimmer).
    fit:
        Which coefficients to fit (the others stay at ``fluid``'s).
    upper:
        Upper bound of every coefficient [-] (lower bound 0).
    max_nfev:
        Most least-squares evaluations [-].
    t0:
        The recording's gait-clock start [s] (default its first sample).
    phase_points:
        Samples per stroke of the recording's phase grid [-].
    """
    params = _check_params(params)
    names = _check_fitted(fit)
    if isinstance(strokes, bool) or not isinstance(strokes, (int, np.integer)) or strokes < 1:
        raise ParameterError(f"strokes = {strokes!r} must be an integer >= 1")
    if not (math.isfinite(upper) and upper > 0):
        raise ParameterError(f"upper = {upper!r} must be a finite number > 0")
    glist = [as_gait(g) for g in (gaits if not isinstance(gaits, (str, Gait)) else [gaits])]
    if not glist:
        raise ParameterError("gaits is empty")
    base = _pin_axes(params, fluid if fluid is not None else MujocoFluid.from_params(params, kutta=1.0))
    from .workbench.mocap import Recording

    if isinstance(target, Recording):
        return _fit_recording(params, target, glist[0], base, names, upper, max_nfev, t0, phase_points)
    scale = np.array(list(FIT_QUANTITIES.values()))
    if isinstance(target, str):
        goal = fit_targets(params, glist, strokes=strokes, model=target)
        kind = f"model {target}"
    else:
        goal = np.asarray(target, dtype=float)
        kind = "array"
        if goal.shape != (len(glist), len(FIT_QUANTITIES)) or not np.all(np.isfinite(goal)):
            raise ParameterError(
                f"target has shape {goal.shape}; expected ({len(glist)}, {len(FIT_QUANTITIES)}) finite numbers "
                f"(one row per gait: {', '.join(FIT_QUANTITIES)})"
            )

    def residual(fl: MujocoFluid) -> np.ndarray:
        try:
            got = fit_targets(params, glist, strokes=strokes, model="mujoco", fluid=fl)
        except Exception:  # a coefficient set that blows up: a large residual, not a crash
            return np.full(goal.size, 1e3)
        return ((got - goal) / scale).ravel()

    fl, cost, c0, nfev = _least_squares(residual, base, names, upper, max_nfev)
    achieved = fit_targets(params, glist, strokes=strokes, model="mujoco", fluid=fl)
    info = {"target": kind, "gaits": [g.describe_gait() for g in glist], "strokes": strokes}
    return FluidFit(fl, names, goal, achieved, cost, c0, nfev, info)


def _stroke_profiles(rec: Any, period: float, t0: float | None, n: int | None, pp: int) -> Any:
    from .workbench.mocap import segment_strokes

    return segment_strokes(rec, period, t0=t0, n_strokes=n, phase_points=pp, axis=0.0)


def _fit_recording(
    params: SwimmerParams,
    rec: Any,
    gait: Gait,
    base: MujocoFluid,
    names: tuple[str, ...],
    upper: float,
    max_nfev: int,
    t0: float | None,
    pp: int,
) -> FluidFit:
    from .workbench.compare import pose_of

    clean = rec.resample(None)
    robot = _stroke_profiles(clean, gait.period, t0, None, pp)
    n = int(robot.index.max()) + 1
    goal = np.concatenate([robot.mean("forward"), robot.mean("lateral"), robot.mean("yaw")])
    scale = np.concatenate([np.full(pp, 0.01), np.full(pp, 0.01), np.full(pp, 0.01)])

    def profiles(fl: MujocoFluid) -> np.ndarray:
        res = simulate_mujoco(params, gait, fluid=fl, strokes=n)
        res.raise_for_status()
        mdl = _stroke_profiles(pose_of(res), gait.period, 0.0, n, pp).select(robot.index)
        return np.concatenate([mdl.mean("forward"), mdl.mean("lateral"), mdl.mean("yaw")])

    def residual(fl: MujocoFluid) -> np.ndarray:
        try:
            return (profiles(fl) - goal) / scale
        except Exception:
            return np.full(goal.size, 1e3)

    fl, cost, c0, nfev = _least_squares(residual, base, names, upper, max_nfev)
    info = {"target": f"recording {rec.source}".strip(), "gaits": [gait.describe_gait()], "strokes": n}
    return FluidFit(fl, names, goal, profiles(fl), cost, c0, nfev, info)


def export_mjcf(path: str | Path, params: SwimmerParams = TRIDENT, fluid: MujocoFluid | FluidFit | None = None) -> Path:
    """Write :func:`build_mjcf` of ``params`` and ``fluid`` (a :class:`FluidFit`: its fluid) to ``path``.

    The semi-axes are written out, so the file stands alone. ``added_mass="inertia"`` cannot be
    written as MJCF (MuJoCo always derives the ellipsoid's virtual mass from its size) and is refused.

    Parameters
    ----------
    path:
        The file to write (its folder must exist).
    params:
        The swimmer.
    fluid:
        The fluid or a fit (default :meth:`MujocoFluid.from_params`).
    """
    params = _check_params(params)
    fl = fluid.fluid if isinstance(fluid, FluidFit) else _check_fluid(fluid, params)
    if fl.added_mass != "fluid":
        raise ParameterError(
            f"MujocoFluid.added_mass = {fl.added_mass!r} cannot be exported: MJCF has no way to zero the "
            "ellipsoid model's virtual mass; export added_mass='fluid'"
        )
    p = Path(path)
    if not p.parent.is_dir():
        raise ParameterError(f"out = {str(p)!r}: the folder {str(p.parent)!r} does not exist")
    xml = build_mjcf(params, _pin_axes(params, fl))
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(xml)
    tmp.replace(p)
    return p


# ---------------------------------------------------------------------------------------------
# the missing added-mass acceleration (MuJoCo issue #3452)
# ---------------------------------------------------------------------------------------------


def same_added_mass_params(params: SwimmerParams, fluid: MujocoFluid | None = None) -> SwimmerParams:
    """``params`` with the SC added masses set to the MuJoCo link ellipsoid's (per link)."""
    fl = _check_fluid(fluid, params)
    am = ellipsoid_added_mass(params, fl.semi_axes(params))
    scale = params.n_links if params.coefficient_basis == "total" else 1
    return params.replace(
        added_mass_axial=scale * am["axial"],
        added_mass_transverse=scale * am["transverse"],
        added_inertia=am["rotational"],
    )


def added_mass_effect(
    params: SwimmerParams = TRIDENT,
    gaits: Sequence[Gait | str] = tuple(GAITS),
    *,
    fluid: MujocoFluid | None = None,
    strokes: int = 5,
) -> dict[str, Any]:
    """Per gait: speed and turn per stroke of the SC model with the MuJoCo ellipsoid's added mass,
    of the MuJoCo model as is (``added_mass="fluid"``: the acceleration terms missing) and with that
    added mass in the bodies' inertia (``"inertia"``), and the differences from SC.

    Parameters
    ----------
    params:
        The swimmer (its drag, joints and motor; the added masses are replaced by the ellipsoid's).
    gaits:
        Gaits or preset names.
    fluid:
        The MuJoCo fluid (default :meth:`MujocoFluid.from_params` with the Kutta lift 1).
    strokes:
        Strokes per run [-].
    """
    from .simulate import simulate as _simulate

    params = _check_params(params)
    fl = fluid if fluid is not None else MujocoFluid.from_params(params, kutta=1.0)
    fl = _pin_axes(params, fl)
    same = same_added_mass_params(params, fl)
    rows = []
    for g in gaits:
        gg = as_gait(g)
        runs = {
            "sc": _simulate(same, gg, strokes=strokes),
            "mujoco_fluid": simulate_mujoco(same, gg, fluid=fl.replace(added_mass="fluid"), strokes=strokes),
            "mujoco_inertia": simulate_mujoco(same, gg, fluid=fl.replace(added_mass="inertia"), strokes=strokes),
        }
        row: dict[str, Any] = {"gait": g if isinstance(g, str) else gg.describe_gait()}
        for name, r in runs.items():
            r.raise_for_status()
            row[f"{name}_speed_m_s"] = float(r.metrics["mean_speed_m_s"])
            row[f"{name}_turn_per_stroke_rad"] = float(r.metrics["heading_change_per_stroke_rad"])
            row[f"{name}_positive_work_j"] = float(r.metrics["positive_work_j"])
        for name in ("mujoco_fluid", "mujoco_inertia"):
            row[f"{name}_speed_diff_m_s"] = row[f"{name}_speed_m_s"] - row["sc_speed_m_s"]
            row[f"{name}_turn_diff_rad"] = row[f"{name}_turn_per_stroke_rad"] - row["sc_turn_per_stroke_rad"]
        rows.append(row)
    am = ellipsoid_added_mass(params, fl.semi_axes(params))
    return {
        "rows": rows,
        "fluidcoef": dict(zip(FLUIDCOEF_NAMES, fl.fluidcoef)),
        "semi_axes_m": list(fl.semi_axes(params)),
        "added_mass_per_link": {
            "axial_kg": am["axial"],
            "transverse_kg": am["transverse"],
            "rotational_kg_m2": am["rotational"],
        },
        "strokes": strokes,
    }
