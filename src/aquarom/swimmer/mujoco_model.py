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
the SC model's is per component). :func:`aquarom.swimmer.mujoco_fit` fits the coefficients to the SC model and measures what the missing
added-mass acceleration does; :mod:`aquarom.swimmer.workbench.fluidcoef` fits them to a recording.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._mujoco_gl import mujoco_module
from ..contract import check_horizon, check_memory
from ..errors import ParameterError
from ..params import Params, param
from ..results import Reason
from .gaits import Gait, JointTrajectory, as_gait
from .metrics import METRICS
from .params import TRIDENT, SwimmerParams
from .reference import reference_metrics
from .results import MODEL_IDS, SwimResult, state_names, trajectory_outputs

__all__ = [
    "MujocoFluid",
    "FLUIDCOEF_NAMES",
    "MUJOCO_DEFAULT_FLUIDCOEF",
    "build_mjcf",
    "build_model",
    "fluid_ellipsoid",
    "ellipsoid_added_mass",
    "simulate_mujoco",
    "export_mjcf",
    "pin_axes",
]

#: the five ``fluidcoef`` entries, in MuJoCo's order
FLUIDCOEF_NAMES: tuple[str, ...] = ("blunt", "slender", "angular", "kutta", "magnus")
#: MuJoCo's own default ``fluidcoef``
MUJOCO_DEFAULT_FLUIDCOEF: tuple[float, ...] = (0.5, 0.25, 1.5, 1.0, 1.0)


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
    mujoco = mujoco_module()  # GLBackendError (naming MUJOCO_GL) for a backend MuJoCo refuses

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
    mujoco = mujoco_module()  # GLBackendError (naming MUJOCO_GL) for a backend MuJoCo refuses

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
    params = _check_params(params)
    fluid = _check_fluid(fluid, params)
    if isinstance(samples_per_stroke, bool) or not (
        isinstance(samples_per_stroke, (int, np.integer)) and samples_per_stroke >= 2
    ):
        raise ParameterError(f"samples_per_stroke = {samples_per_stroke!r} must be an integer >= 2")
    sps = int(samples_per_stroke)
    if not (isinstance(max_abs, (int, float)) and max_abs > 0):
        raise ParameterError(f"max_abs = {max_abs!r} must be a number > 0")
    g = as_gait(gait)
    g.check_joints(params.n_joints, params.joint_limit)
    name, value = check_horizon(default=("strokes", 10), integer={"strokes": True}, strokes=strokes, duration=duration)
    if name == "strokes":
        t_end, count = value * g.period, float(value)
    else:
        t_end, count = float(value), float(value) / g.period
        if round(count) >= 1 and abs(count - round(count)) <= 1e-9 * count:
            count = float(round(count))
    if isinstance(g, JointTrajectory) and not g.covers(t_end):
        raise ParameterError(
            f"the JointTrajectory covers {g.t[-1]:g} s but the run needs {t_end:g} s "
            "(give more samples or periodic=True)"
        )
    n_out = max(2, int(math.ceil(count * sps - 1e-9)) + 1)
    check_memory(
        float(n_out) * 2 * (4 * params.n_links + 11) * 8,
        what=f"{n_out:.3g} output samples at samples_per_stroke = {sps}",
        remedy="give fewer strokes (or a shorter duration), or a smaller samples_per_stroke",
    )
    t, Y, reason, message, t_reached, nsteps, seconds = _run(params, g, fluid, t_end, n_out, max_abs)
    bp = g.breakpoints(t_end, params.n_joints)
    whole = count == int(count)
    info = {
        "model": MODEL_IDS["mujoco"],
        "solver": {"name": "mujoco", "integrator": fluid.integrator, "timestep": fluid.timestep},
        "backend": "mujoco",
        "gait": g.describe_gait(),
        "strokes": int(count) if whole else count,
        "duration_s": t_end,
        "samples_per_stroke": sps,
        "period": g.period,
        "breakpoints": np.asarray(bp, dtype=float).tolist(),
        "t_reached": t_reached,
        "nfev": nsteps,
        "seconds": seconds,
        "fluid": {f: getattr(fluid, f) for f in _fluid_fields()},
        "semi_axes": list(fluid.semi_axes(params)),
    }
    names, units = state_names("sc", params.n_links)
    common: dict[str, Any] = dict(info=info, gait=g, model="mujoco", strokes=int(count) if whole else count)
    if reason is not Reason.SUCCESS:
        return SwimResult(
            t,
            Y,
            names,
            units,
            params,
            "failed",
            reason.describe(message),
            metrics={k: math.nan for k in METRICS},
            reason=reason,
            **common,
        )
    mets = reference_metrics(params, g, "sc", t, Y, bp, count, sps)
    outputs, ounits = trajectory_outputs(params, g, "sc", t, Y)
    return SwimResult(
        t,
        Y,
        names,
        units,
        params,
        "success",
        "",
        outputs,
        ounits,
        metrics={k: float(mets[k]) for k in METRICS},
        **common,
    )


def _fluid_fields() -> tuple[str, ...]:
    import dataclasses

    return tuple(f.name for f in dataclasses.fields(MujocoFluid))


def _run(
    params: SwimmerParams, g: Gait, fluid: MujocoFluid, t_end: float, n_out: int, max_abs: float
) -> tuple[np.ndarray, np.ndarray, Reason, str, float, int, float]:
    mujoco = mujoco_module()  # GLBackendError (naming MUJOCO_GL) for a backend MuJoCo refuses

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


def pin_axes(params: SwimmerParams, fluid: MujocoFluid) -> MujocoFluid:
    """``fluid`` with its semi-axes [m] written out (those of :func:`fluid_ellipsoid` when derived)."""
    a, b, c = fluid.semi_axes(params)
    return fluid.replace(semi_length=a, semi_width=b, semi_height=c)


def export_mjcf(path: str | Path, params: SwimmerParams = TRIDENT, fluid: Any = None) -> Path:
    """Write :func:`build_mjcf` of ``params`` and ``fluid`` (or a fit's ``fluid``) to ``path``.

    The semi-axes are written out, so the file stands alone. ``added_mass="inertia"`` cannot be
    written as MJCF (MuJoCo always derives the ellipsoid's virtual mass from its size) and is refused.

    Parameters
    ----------
    path:
        The file to write (its folder must exist).
    params:
        The swimmer.
    fluid:
        A :class:`MujocoFluid` or a fit (its ``fluid``; default :meth:`MujocoFluid.from_params`).
    """
    params = _check_params(params)
    fl = _check_fluid(getattr(fluid, "fluid", fluid), params)
    if fl.added_mass != "fluid":
        raise ParameterError(
            f"MujocoFluid.added_mass = {fl.added_mass!r} cannot be exported: MJCF has no way to zero the "
            "ellipsoid model's virtual mass; export added_mass='fluid'"
        )
    p = Path(path)
    if not p.parent.is_dir():
        raise ParameterError(f"out = {str(p)!r}: the folder {str(p.parent)!r} does not exist")
    xml = build_mjcf(params, pin_axes(params, fl))
    tmp = p.with_name(p.name + ".tmp")
    tmp.write_text(xml)
    tmp.replace(p)
    return p
