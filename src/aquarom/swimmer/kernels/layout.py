"""The data layout the compiled swimmer kernels share with Python, declared once and read by name.

Nothing here imports numba: :mod:`aquarom.swimmer.simulate` packs its inputs with
these names without compiling anything.

* :data:`PARAM` -- the float parameter vector of one simulation (:func:`pack_params`);
* :data:`METRIC` -- the columns of the metrics array (:data:`aquarom.swimmer.metrics.METRICS`);
* :data:`INFO` -- the solver counters returned per simulation;
* :data:`GAIT` -- the columns of a gait's joint table (:data:`aquarom.swimmer.gaits.TABLE_COLUMNS`);
* :data:`SROW` -- the rows of the generic path's scratch array.

Each is an instance of a :class:`~typing.NamedTuple` whose fields are the names and whose
values are the indices; numba freezes such a global into the compiled code, so
``P[PARAM.link_length]`` compiles to a load at a constant offset, exactly like ``P[7]``
(checked in the generated LLVM IR), and the on-disk cache keeps working.

numba's cache is keyed to the source file of each compiled function only: a kernel
compiled against an older version of this layout (or of a kernel it calls from another
file) would be loaded stale. :data:`SOURCE_ID` fingerprints everything the compiled code
depends on; every kernel module compiles it in (``built_from()``), and
:func:`aquarom.swimmer.kernels.driver.ensure_current` discards the on-disk cache when a
module was built from another version.
"""

from __future__ import annotations

import collections
import zlib
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..gaits import KIND_BUEHLER, KIND_PPOLY, KIND_SINUSOID, TABLE_COLUMNS
from ..metrics import METRICS
from ..params import SwimmerParams

__all__ = [
    "ParamIndex",
    "PARAM",
    "N_PARAMS",
    "METRIC",
    "N_METRICS",
    "InfoIndex",
    "INFO",
    "N_INFO",
    "GAIT",
    "ScratchRow",
    "SROW",
    "N_SROWS",
    "MODEL_SC",
    "MODEL_PF",
    "MODEL_HYBRID",
    "MODEL_LIGHTHILL",
    "MODEL_CODES",
    "MOTOR_NONE",
    "MOTOR_DC",
    "MOTOR_SYMMETRIC",
    "MOTOR_CODES",
    "KIND_SINUSOID",
    "KIND_BUEHLER",
    "KIND_PPOLY",
    "SOURCE_ID",
    "pack_params",
    "n_states",
]


class ParamIndex(NamedTuple):
    """Positions in the parameter vector ``P`` of one simulation (units: SI)."""

    n_links: int  # number of links N
    base_link: int  # index of the base (central) link, 0-based from the head
    link_mass: int  # link body mass [kg]
    link_inertia: int  # link body inertia about the centroid [kg m^2]
    mass_axial: int  # axial inertia of a link: body + added [kg]
    mass_transverse: int  # transverse inertia: body + added [kg]
    inertia_rot: int  # rotational inertia: body + added [kg m^2]
    link_length: int  # link length [m]
    drag_axial: int  # axial drag coefficient per link [kg/m]
    drag_transverse: int  # transverse drag coefficient per link [kg/m]
    center_of_pressure: int  # centre of pressure, fraction of L from the inner joint
    stiffness: int  # PD stiffness [N m/rad]
    damping: int  # PD damping [N m s/rad]
    stall_torque: int  # stall torque [N m]
    no_load_speed: int  # no-load speed [rad/s]
    motor: int  # MOTOR_NONE, MOTOR_DC or MOTOR_SYMMETRIC
    total_mass: int  # robot mass for the cost of transport [kg]
    total_length: int  # robot length for the Reynolds number [m]
    kinematic_viscosity: int  # [m^2/s]
    gravity: int  # [m/s^2]
    generic: int  # 1: force the generic N-link path even for N = 3 (tests, benchmark)
    added_mass_form: int  # SC added-mass force: 0 Kirchhoff, 1 the paper's -R M_a R^T p''
    transverse_drag: int  # SC transverse drag: 0 at the centre of pressure, 1 strip theory
    added_mass_origin: int  # SC added mass of the outer links about: 0 their centroid, 1 their inner joint
    torque_command: int  # 1: the joint command is the torque demand [N m] (no PD law); 0: the PD setpoint [rad]
    wake_added_mass: int  # Lighthill: transverse added mass per unit length for the tail's wake force [kg/m]; else 0
    coupled_table: int  # hybrid: 1 when the coupled added mass comes from the table (three links), else 0
    table_lo: int  # first grid value of the added-mass table's joint-angle axes [rad]
    table_h: int  # grid spacing of the added-mass table [rad]


PARAM = ParamIndex(*range(len(ParamIndex._fields)))
N_PARAMS = len(PARAM)

MetricIndex = collections.namedtuple("MetricIndex", METRICS)
#: columns of the metrics array, by metric name
METRIC = MetricIndex(*range(len(METRICS)))
N_METRICS = len(METRICS)


class InfoIndex(NamedTuple):
    """Positions in the per-simulation info array the kernels fill."""

    t_reached: int  # time reached [s]
    nfev: int  # vector-field evaluations
    nstep: int  # trial steps
    naccept: int  # accepted steps
    nreject: int  # rejected steps
    ncut: int  # steps cut at a motor-limit switch (events)


INFO = InfoIndex(*range(len(InfoIndex._fields)))
N_INFO = len(INFO)

GaitColumn = collections.namedtuple("GaitColumn", TABLE_COLUMNS)
#: columns of a gait's joint table (:meth:`aquarom.swimmer.gaits.Gait.joint_table`), by name
GAIT = GaitColumn(*range(len(TABLE_COLUMNS)))


class ScratchRow(NamedTuple):
    """Rows of the generic path's scratch array ``S`` (width N + 2)."""

    th: int  # link headings
    om: int  # link angular velocities
    ct: int  # cos(heading)
    st: int  # sin(heading)
    cx: int  # centroids x
    cy: int  # centroids y
    px: int  # joints x
    py: int  # joints y
    ax: int  # velocity-product centroid accelerations x
    ay: int  # ... y
    ju: int  # Jacobian row along the link
    jn: int  # Jacobian row across the link
    jw: int  # angular Jacobian row
    rhs: int  # Q - h
    q: int  # generalised coordinates
    qd: int  # generalised velocities
    qdd: int  # generalised accelerations (solution)


SROW = ScratchRow(*range(len(ScratchRow._fields)))
N_SROWS = len(SROW)

MODEL_SC = 0
MODEL_PF = 1
MODEL_HYBRID = 2
MODEL_LIGHTHILL = 3
#: model name -> the integer code the kernels take (hybrid and Lighthill have the SC state and joints)
MODEL_CODES: dict[str, int] = {"sc": MODEL_SC, "pf": MODEL_PF, "hybrid": MODEL_HYBRID, "lighthill": MODEL_LIGHTHILL}

MOTOR_NONE = 0
MOTOR_DC = 1
MOTOR_SYMMETRIC = 2
#: ``SwimmerParams.motor_model`` -> code
MOTOR_CODES: dict[str, int] = {"none": MOTOR_NONE, "dc": MOTOR_DC, "symmetric": MOTOR_SYMMETRIC}


def n_states(model: str, n_links: int) -> int:
    """State size: SC (and hybrid, Lighthill) ``[q, qdot, W+, W, E_drag]`` = 2(N+2)+3; PF ``[x, y, theta]`` = 3."""
    return 3 if model == "pf" else 2 * (n_links + 2) + 3


def pack_params(params: SwimmerParams, model: str) -> np.ndarray:
    """The float vector :data:`PARAM` the compiled kernels read for ``params`` under ``model``."""
    P = np.zeros(N_PARAMS)
    P[PARAM.n_links] = params.n_links
    P[PARAM.base_link] = params.base_link
    P[PARAM.link_length] = params.link_length
    if model != "pf":
        m = params.link_mass
        inertia = params.link_inertia
        P[PARAM.link_mass] = m
        P[PARAM.link_inertia] = inertia
        P[PARAM.mass_axial] = m + params.per_link("added_mass_axial")
        P[PARAM.mass_transverse] = m + params.per_link("added_mass_transverse")
        P[PARAM.inertia_rot] = inertia + params.added_inertia
        P[PARAM.drag_axial] = params.per_link("drag_axial")
        P[PARAM.drag_transverse] = params.per_link("drag_transverse")
        P[PARAM.added_mass_form] = 1.0 if params.added_mass_form == "paper" else 0.0
        P[PARAM.transverse_drag] = 1.0 if params.transverse_drag == "strip" else 0.0
        P[PARAM.added_mass_origin] = 1.0 if params.added_mass_origin == "inner_joint" else 0.0
    else:
        e = params.pf_ellipse()
        P[PARAM.link_mass] = e["mass"]
        P[PARAM.link_inertia] = e["inertia"]
        P[PARAM.mass_axial] = e["mass"] + e["added_axial"]
        P[PARAM.mass_transverse] = e["mass"] + e["added_transverse"]
        P[PARAM.inertia_rot] = e["inertia"] + e["added_rotational"]
    P[PARAM.center_of_pressure] = params.center_of_pressure
    P[PARAM.stiffness] = params.stiffness
    P[PARAM.damping] = params.damping
    P[PARAM.stall_torque] = params.stall_torque
    P[PARAM.no_load_speed] = params.no_load_speed
    P[PARAM.motor] = MOTOR_CODES[params.motor_model]
    P[PARAM.total_mass] = params.total_mass
    P[PARAM.total_length] = params.total_length
    P[PARAM.kinematic_viscosity] = params.kinematic_viscosity
    P[PARAM.gravity] = params.gravity
    return P


def _source_id() -> int:
    """Fingerprint of what the compiled kernels are built from: their sources, the integrator's,
    the numba policy, and the layouts above."""
    here = Path(__file__).resolve().parent
    integrate = here.parents[1] / "integrate"
    files = sorted(here.glob("*.py")) + [integrate / "dopri5.py", integrate / "numba_settings.py"]
    crc = 0
    for f in files:
        crc = zlib.crc32(f.read_bytes(), crc)
    layouts = (
        ParamIndex._fields,
        METRICS,
        InfoIndex._fields,
        TABLE_COLUMNS,
        ScratchRow._fields,
        (
            MODEL_SC,
            MODEL_PF,
            MODEL_HYBRID,
            MODEL_LIGHTHILL,
            MOTOR_NONE,
            MOTOR_DC,
            MOTOR_SYMMETRIC,
            KIND_SINUSOID,
            KIND_BUEHLER,
            KIND_PPOLY,
        ),
    )
    return zlib.crc32(repr(layouts).encode(), crc) & 0x7FFFFFFF


#: fingerprint of the kernels' sources and layouts (see the module docstring)
SOURCE_ID: int = _source_id()
