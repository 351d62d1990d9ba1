"""``aquarom reproduce swimmer``: the Trident paper's model claims beside ours.

The claims are small functions registered in :data:`reproduce` (an
:class:`aquarom.claims.ClaimRegistry`, the provider ``aquarom.swimmer.reproduce:reproduce``);
the runs they share are computed once per reproduction (:meth:`aquarom.claims.Context.memo`).
``aquarom reproduce trident.sc.rowing.speed_vs_robot`` runs one of them. (The claim ids keep
their ``trident.`` prefix: they are stable identifiers of results already published.)

Every claim's status is derived from our numbers; where a claim does not follow it says
``differs`` with the evidence. The paper leaves several conventions open; the section's
tables show what each choice changes (coefficients per link or for the whole robot, the
joint-sign mapping, the centre of pressure, the motor model), run both ways.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import refs
from ..claims import (
    Assumption,
    Claim,
    ClaimRegistry,
    Context,
    compare_exact,
    compare_number,
    compare_range,
    inconsistent,
    sensitivity,
)
from ..integrate.options import Dopri5, ScipyIVP
from ..plotting import subplots
from . import geometry as geo
from .gaits import GAITS, BuehlerGait, Gait, SinusoidGait
from .geometry_plots import plot_geometry
from .params import TRIDENT, SwimmerParams
from .reference import kinetic_energy, paper_form_power
from .results import SwimResult
from .simulate import simulate

__all__ = ["reproduce", "CLAIMS"]

PAPER = refs.TRIDENT.file
ROBOT_ROWING_SPEED = 0.025  # m/s, sec. IV-B: the hardware optimum "traveled at an average of 2.5 cm/s"
ROBOT_SINUSOID_PEAK = 0.018  # m/s, sec. IV-A: "peak speeds of 1.8cm/s"
ROBOT_BEST_TURN_DEG = 10.0  # deg/stroke, sec. IV-C: Z-turn "turning up to 10 deg per stroke"
#: strokes of every run from rest (the paper's runs are 10 strokes)
STROKES = 10
P = TRIDENT
PL = TRIDENT.replace(coefficient_basis="per_link")

_README = "docs/guides/swimmer.md"
#: our assumptions where the paper is silent or ambiguous (the provenance of the claims)
COEFFICIENTS = Assumption(
    "Table I's C_dL, C_df, m_LL, m_ff are whole-robot totals, 1/N per link (coefficient_basis='total')",
    _README + ": Per-link vs total coefficients",
    ("per-link reading (every link the full value)",),
)
CENTRE_OF_PRESSURE = Assumption(
    "drag acts at the link centroid (center_of_pressure = 0.5)",
    _README + "; the section's conventions table",
    ("centre of pressure at 3/4", "at the outer end", "strip theory"),
)
MOTOR = Assumption(
    "Table I's PD gains with a DC motor limit", _README + "; the section's conventions table", ("ideal tracking",)
)
SINUSOID = Assumption(
    "sinusoid at Table I's theta_max = 39 deg with phi = 90 deg, 1 Hz for the paper's 14 cm/s",
    "aquarom.swimmer.gaits.GAITS['sinusoid']; the section's amplitude table",
    ("0.5 Hz", "2 Hz"),
)
DUTY = Assumption("sec. IV-B's 'duty=0.22%' read as Table I's 22 %", "claim trident.duty_typo")
TURN_GAITS = Assumption(
    "the turning gaits (biased-sinusoid offset, limping-turn asymmetry, z-turn phase lag) are our reconstructions",
    _README + ": gait presets (the paper gives no parameters)",
)
WATER = Assumption("water at 25 degC (nu = 0.893e-6 m^2/s)", "aquarom.swimmer.params.TRIDENT")
TABLE1 = "Table I (link masses, lengths, drag and added-mass coefficients, PD gains, motor)"

#: the provider ``aquarom reproduce swimmer`` runs (its first section)
reproduce = ClaimRegistry("swimmer", title="Trident three-link swimmer: PF and SC models", paper=refs.TRIDENT)
CLAIMS = reproduce


# ---------------------------------------------------------------------------------------------
# helpers and the runs the claims share
# ---------------------------------------------------------------------------------------------


def _axis_class(direction: float) -> str:
    """Classify a displacement direction (rad from the initial central-link axis)."""
    c = abs(math.cos(direction))
    if c >= math.cos(math.radians(30)):
        return "along the body axis"
    if c <= math.sin(math.radians(30)):
        return "across the body axis"
    return "oblique"


def _run(params: SwimmerParams, gait: Gait, model: str, strokes: int) -> SwimResult:
    r = simulate(params, gait, model=model, strokes=strokes)
    r.raise_for_status()
    return r


def _summary(r: SwimResult) -> dict[str, float]:
    m = r.metrics
    return {
        "speed_cm_s": 100 * m["mean_speed_m_s"],
        "forward_cm": 100 * m["forward_displacement_m"],
        "lateral_cm": 100 * m["lateral_displacement_m"],
        "direction_deg": math.degrees(m["direction_rad"]),
        "heading_deg_per_stroke": math.degrees(m["heading_change_per_stroke_rad"]),
    }


def _fmt(r: SwimResult) -> str:
    s = _summary(r)
    return (
        f"forward {s['forward_cm']:.2f} cm, lateral {s['lateral_cm']:.2f} cm, heading "
        f"{s['heading_deg_per_stroke']:+.2f} deg/stroke"
    )


def _sinusoid() -> SinusoidGait:
    g = GAITS["sinusoid"]
    assert isinstance(g, SinusoidGait)
    return g


def _rowing() -> BuehlerGait:
    g = GAITS["rowing"]
    assert isinstance(g, BuehlerGait)
    return g


def _pf_sinusoid(ctx: Context) -> dict[float, SwimResult]:
    """The PF model under the sinusoid at 0.5, 1 and 2 Hz."""
    sin = _sinusoid()
    return ctx.memo(
        "pf.sinusoid", lambda: {hz: _run(P, sin.replace(period=1.0 / hz), "pf", STROKES) for hz in (0.5, 1.0, 2.0)}
    )


def _pf_rowing(ctx: Context) -> SwimResult:
    return ctx.memo("pf.rowing", lambda: _run(P, _rowing(), "pf", STROKES))


def _sc_rowing(ctx: Context) -> dict[str, SwimResult]:
    """The SC model rowing, coefficients as totals and per link."""
    return ctx.memo(
        "sc.rowing", lambda: {name: _run(p, _rowing(), "sc", STROKES) for name, p in (("total", P), ("per_link", PL))}
    )


def _hypotheses(ctx: Context) -> dict[str, Any]:
    return ctx.memo("sc.rowing.hypotheses", lambda: _rowing_hypotheses(P, PL, _rowing(), STROKES))


def _tracking_runs(ctx: Context) -> dict[tuple[str, str], dict[str, float]]:
    return ctx.memo(
        "sc.rowing.tracking",
        lambda: {
            (basis, motor): _tracking(p.replace(motor_model=motor), _rowing(), STROKES)
            for basis, p in (("total", P), ("per_link", PL))
            for motor in ("dc", "none")
        },
    )


def _energy_strokes(ctx: Context) -> int:
    return 3 if ctx.quick else STROKES


def _energy(ctx: Context) -> dict[tuple[str, str], dict[str, float]]:
    e_strokes = _energy_strokes(ctx)
    return ctx.memo(
        "sc.rowing.energy",
        lambda: {
            (form, basis): _energy_defect(p.replace(added_mass_form=form), _rowing(), e_strokes)
            for form in ("kirchhoff", "paper")
            for basis, p in (("total", P), ("per_link", PL))
        },
    )


def _within_stroke(ctx: Context) -> dict[str, float]:
    """The rowing run's lateral oscillation in its last stroke (and, in a full run, the compiled paper
    form against the numpy Newton-Euler)."""

    def compute() -> dict[str, float]:
        row = _rowing()
        sc_osc = _run_sampled(P, row, STROKES, 500)
        last = slice((STROKES - 1) * 500, STROKES * 500 + 1)
        osc = {
            "vy_min_cm_s": 100 * float(sc_osc["vy"][last].min()),
            "vy_max_cm_s": 100 * float(sc_osc["vy"][last].max()),
            "lateral_excursion_cm": 100 * float(np.ptp(sc_osc["y"][last])),
            "max_abs_heading_rad": float(np.max(np.abs(sc_osc["theta"]))),
            "max_abs_x_m": float(np.max(np.abs(sc_osc["x"]))),
        }
        if not ctx.quick:
            # the compiled paper form against the independent numpy Newton-Euler (slow: two strokes)
            pp = P.replace(added_mass_form="paper")
            a = simulate(pp, row, strokes=2, solver=Dopri5(rtol=1e-10, atol=1e-12))
            b = simulate(
                pp, row, strokes=2, backend="reference", solver=ScipyIVP(method="DOP853", rtol=1e-10, atol=1e-12)
            )
            osc["paper_form_compiled_vs_numpy_m"] = float(np.max(np.abs(a.states[:, :5] - b.states[:, :5])))
        return osc

    return ctx.memo("sc.rowing.within_stroke", compute)


def _sc_sinusoid(ctx: Context) -> dict[str, SwimResult]:
    return ctx.memo(
        "sc.sinusoid",
        lambda: {name: _run(p, _sinusoid(), "sc", STROKES) for name, p in (("total", P), ("per_link", PL))},
    )


def _turns(ctx: Context) -> dict[str, dict[str, SwimResult]]:
    """Both models under the three turning gaits, 9 strokes."""

    def compute() -> dict[str, dict[str, SwimResult]]:
        turn = {}
        for name in ("biased-sinusoid", "limping-turn", "z-turn"):
            g: Any = GAITS[name]
            if name == "biased-sinusoid":
                g = g.replace(period=0.5)  # the 2 Hz test, where the robot turned in the predicted direction
            turn[name] = {m: _run(P, g, m, 9) for m in ("pf", "sc")}
        return turn

    return ctx.memo("turns", compute)


# ---------------------------------------------------------------------------------------------
# Table I
# ---------------------------------------------------------------------------------------------


@reproduce.add("trident.table1.robot_mass", tags=("quick",), inputs=("Table I link masses",))
def table1_robot_mass(ctx: Context) -> Claim:
    """Table I's link masses make the 360 g robot."""
    return compare_number(
        "trident.table1.robot_mass",
        paper=PAPER,
        where="sec. II, Table I",
        claim="Trident is a 360 g robot of three 120 g links",
        paper_value=0.360,
        our_value=P.total_mass,
        unit="kg",
        rel=1e-9,
        why_tolerance="exact arithmetic on the table's values",
        if_differs="three links of Table I's mass do not make 360 g",
    )


@reproduce.add("trident.duty_typo", tags=("quick",), inputs=("sec. IV-B duty", "Table I duty", "Table I motor"))
def duty_typo(ctx: Context) -> Claim:
    """Sec. IV-B's duty factor contradicts Table I's."""
    return inconsistent(
        "trident.duty_typo",
        paper=PAPER,
        where="sec. IV-B vs Table I",
        claim="the hardware optimum's duty factor",
        paper_value="0.22 %",
        our_value="22 %",
        unit="-",
        explanation="Sec. IV-B prints 'duty=0.22%'; Table I gives 22 % for the same optimum. A 0.22 % duty would "
        "make the power stroke 3 ms of a 1.38 s period, beyond the motor (no-load speed 22.5 rad/s "
        "needs 23 ms for the 30 deg stroke). We use 22 %.",
    )


# ---------------------------------------------------------------------------------------------
# PF: sinusoid
# ---------------------------------------------------------------------------------------------


@reproduce.material
def pf_amplitude_table(ctx: Context) -> None:
    """Table: the PF sinusoid's speed against the amplitude and phase the paper does not give."""
    ctx.step("PF sinusoid")
    sin = _sinusoid()
    amp_rows = []
    for amp in (20, 30, 39, 45):
        for ph in (45, 90, 135):
            g = sin.replace(theta_max=math.radians(amp), phase=math.radians(ph))
            rr = _run(P, g, "pf", 2)
            amp_rows.append([amp, ph, round(100 * rr.metrics["mean_speed_m_s"], 2)])
    ctx.add_table(
        "PF sinusoid at 1 Hz: mean speed [cm/s] against the amplitude and phase the paper does not give",
        ["theta_max [deg]", "phi [deg]", "speed [cm/s]"],
        amp_rows,
    )


@reproduce.add("trident.pf.sinusoid.speed", inputs=(TABLE1, "sec. III-D sinusoid form"), assumptions=(SINUSOID,))
def pf_sinusoid_speed(ctx: Context) -> Claim:
    """The PF model's speed under the sinusoid."""
    pf = _pf_sinusoid(ctx)
    pf_speed = {hz: 100 * r.metrics["mean_speed_m_s"] for hz, r in pf.items()}
    return compare_number(
        "trident.pf.sinusoid.speed",
        paper=PAPER,
        where="sec. IV-A, Fig. 4b",
        claim="the PF model predicts about 14 cm/s for the sinusoidal gait",
        paper_value=14.0,
        our_value=pf_speed[1.0],
        unit="cm/s",
        rel=0.5,
        why_tolerance="the paper gives neither the sinusoid's amplitude and phase nor the frequency of its 14 cm/s; "
        "we use Table I's 39 deg, phi = 90 deg, 1 Hz (the middle test frequency); the PF speed scales "
        "with frequency and amplitude (table), so only the order of magnitude is comparable",
        if_differs=lambda: f"PF speeds at 0.5/1/2 Hz: {pf_speed[0.5]:.1f}/{pf_speed[1.0]:.1f}/{pf_speed[2.0]:.1f} cm/s",
        sensitivity=[
            sensitivity(
                SINUSOID.name,
                f"the 14 cm/s at {hz:g} Hz",
                agrees=abs(pf_speed[hz] - 14.0) <= 0.5 * 14.0,
                our_value=pf_speed[hz],
                note="PF speed [cm/s]",
            )
            for hz in (0.5, 2.0)
        ],
        details={
            "speed_cm_s_by_hz": pf_speed,
            "robot_peak_cm_s": 100 * ROBOT_SINUSOID_PEAK,
            "ratio_to_robot_peak_by_hz": {hz: v / (100 * ROBOT_SINUSOID_PEAK) for hz, v in pf_speed.items()},
        },
    )


@reproduce.add("trident.pf.sinusoid.direction", inputs=(TABLE1, "sec. III-D sinusoid form"), assumptions=(SINUSOID,))
def pf_sinusoid_direction(ctx: Context) -> Claim:
    """The PF model swims along its body axis under the sinusoid."""
    pf = _pf_sinusoid(ctx)
    d1 = pf[1.0].metrics["direction_rad"]
    cls = _axis_class(d1)
    head_first = math.cos(d1) > 0
    return compare_exact(
        "trident.pf.sinusoid.direction",
        paper=PAPER,
        where="sec. III-E, IV-A, Fig. 4a-b",
        claim="under the phase-offset sinusoid the PF model swims undulating along its body axis",
        paper_value="along the body axis",
        our_value=cls,
        note=f"net displacement {math.degrees(d1):.0f} deg from the initial central-link axis: "
        f"{'head' if head_first else 'tail'} first with phi added to the rear joint; phi -> -phi reverses it",
        if_differs=lambda: f"net displacement {math.degrees(d1):.0f} deg from the initial body axis",
        details=_summary(pf[1.0]),
    )


@reproduce.add(
    "trident.pf.sinusoid.frequency_independent", inputs=(TABLE1, "sec. III-D sinusoid form"), assumptions=(SINUSOID,)
)
def pf_sinusoid_frequency_independent(ctx: Context) -> Claim:
    """The PF model's displacement per stroke does not depend on the frequency."""
    pf = _pf_sinusoid(ctx)
    per_stroke = {hz: 100 * r.metrics["displacement_m"] / STROKES for hz, r in pf.items()}
    dirs = {hz: math.degrees(r.metrics["direction_rad"]) for hz, r in pf.items()}
    vals = np.array(list(per_stroke.values()))
    # equal to the integration tolerance: 0.01 deg in direction, 1e-4 relative in length
    same = np.ptp(list(dirs.values())) < 0.01 and np.ptp(vals) < 1e-4 * vals.mean()
    return compare_exact(
        "trident.pf.sinusoid.frequency_independent",
        paper=PAPER,
        where="sec. IV-A, Fig. 4b-c",
        claim="the PF model predicts one direction at every frequency (the robot moved as predicted at 0.5 Hz, "
        "opposite at 2 Hz, sideways at 1 Hz: 'unmodeled' frequency dependence)",
        paper_value="frequency-independent",
        our_value="frequency-independent" if same else "frequency-dependent",
        note="the zero-momentum reconstruction is kinematic: displacement per stroke depends on the shape path only",
        if_differs=lambda: f"directions {dirs}, displacement per stroke {per_stroke} cm",
        details={"direction_deg_by_hz": dirs, "displacement_per_stroke_cm_by_hz": per_stroke},
    )


# ---------------------------------------------------------------------------------------------
# rowing
# ---------------------------------------------------------------------------------------------


@reproduce.add("trident.pf.rowing.no_net_motion", inputs=(TABLE1, "sec. IV-B rowing optimum"), assumptions=(DUTY,))
def pf_rowing_no_net_motion(ctx: Context) -> Claim:
    """The PF model does not move under the reciprocal rowing stroke."""
    ctx.step("rowing, both models")
    pf_row = _pf_rowing(ctx)
    amp = np.ptp(pf_row["y"])
    return compare_number(
        "trident.pf.rowing.no_net_motion",
        paper=PAPER,
        where="sec. IV-A, Fig. 4f",
        claim="the PF model predicts no net motion for the rowing gait",
        paper_value=0.0,
        our_value=100 * pf_row.metrics["mean_speed_m_s"],
        unit="cm/s",
        abs=0.01,
        why_tolerance="'no net motion': below 1/250 of the robot's 2.5 cm/s",
        note=f"the in-phase stroke retraces one line in shape space, so the geometric phase is zero; "
        f"it oscillates {100 * amp:.2f} cm per stroke",
        if_differs="the PF model moves under a reciprocal stroke",
        details={"oscillation_cm": 100 * amp},
    )


@reproduce.add(
    "trident.pf.rowing.slides_perpendicular", inputs=(TABLE1, "sec. IV-B rowing optimum"), assumptions=(DUTY,)
)
def pf_rowing_slides_perpendicular(ctx: Context) -> Claim:
    """Under rowing the PF model slides back and forth across its central link."""
    pf_row = _pf_rowing(ctx)
    cov = np.cov(np.vstack([pf_row["x"], pf_row["y"]]))
    w, v = np.linalg.eigh(cov)
    axis = v[:, np.argmax(w)]
    slide = math.degrees(math.acos(min(1.0, abs(axis[0]))))  # angle from the central link's axis
    return compare_range(
        "trident.pf.rowing.slides_perpendicular",
        paper=PAPER,
        where="sec. III-E",
        claim="with the rowing control the PF model only slides back and forth near perpendicular to its centre",
        paper_value="near 90 deg",
        our_value=slide,
        unit="deg",
        low=60.0,
        high=90.0,
        why_tolerance="'near perpendicular' read as within 30 deg of it",
        if_differs=lambda: f"the oscillation's principal axis is {slide:.0f} deg from the central link",
    )


@reproduce.add(
    "trident.sc.rowing.consistent_direction",
    inputs=(TABLE1, "sec. IV-B rowing optimum", "eq. 1"),
    assumptions=(COEFFICIENTS, CENTRE_OF_PRESSURE, MOTOR, DUTY),
)
def sc_rowing_consistent_direction(ctx: Context) -> Claim:
    """Every SC rowing stroke moves the same way."""

    def _consistent(basis: str) -> tuple[bool, np.ndarray]:
        lat = _sc_rowing(ctx)[basis].stroke_profile()[1:, -1, 1]
        return bool(np.all(np.sign(lat) == np.sign(lat[0])) and abs(lat[0]) > 0), lat

    consistent, lat = _consistent("total")
    consistent_pl, _ = _consistent("per_link")
    return compare_exact(
        "trident.sc.rowing.consistent_direction",
        paper=PAPER,
        where="sec. III-E, IV-A, Fig. 4d-f",
        claim="the SC model rows in a consistent direction",
        paper_value="consistent",
        our_value="consistent" if consistent else "inconsistent",
        note=f"every stroke after the first moves {'+' if lat[0] > 0 else '-'}y (across the central link, "
        "the stroke being mirror-symmetric about its perpendicular bisector)",
        if_differs=lambda: f"per-stroke lateral displacements {np.round(100 * lat, 3).tolist()} cm",
        details={"per_stroke_lateral_cm": (100 * lat).tolist()},
        sensitivity=[
            sensitivity(
                COEFFICIENTS.name,
                COEFFICIENTS.alternatives[0],
                agrees=consistent_pl,
                our_value="consistent" if consistent_pl else "inconsistent",
            )
        ],
    )


@reproduce.material
def sc_rowing_conventions_table(ctx: Context) -> None:
    """Table: SC rowing under the conventions the paper leaves open."""
    conv_rows = []
    for basis, p in (("total", P), ("per_link", PL)):
        for cp in (0.5, 0.75):
            for motor in ("dc", "none"):
                rr = _run(p.replace(center_of_pressure=cp, motor_model=motor), _rowing(), "sc", STROKES)
                s = _summary(rr)
                conv_rows.append(
                    [
                        basis,
                        cp,
                        motor,
                        round(s["speed_cm_s"], 3),
                        round(s["lateral_cm"] / STROKES, 3),
                        round(s["speed_cm_s"] / (100 * ROBOT_ROWING_SPEED), 3),
                    ]
                )
    ctx.add_table(
        "SC rowing (Table I gait, 10 strokes from rest) under the open conventions",
        [
            "coefficients",
            "centre of pressure",
            "motor",
            "speed [cm/s]",
            "lateral per stroke [cm]",
            "speed / robot's 2.5 cm/s",
        ],
        conv_rows,
    )


@reproduce.material
def sc_rowing_hypotheses_table(ctx: Context) -> None:
    """Table: the SC rowing speed under each hypothesis for the paper's faster prediction."""
    ctx.step("rowing speed: hypotheses")
    hyp = _hypotheses(ctx)
    hyp_rows = []
    for cid, h in hyp.items():
        for basis in ("total", "per_link"):
            if cid.startswith("no_recoil") and basis == "per_link":
                continue  # independent of the coefficients' scale
            v = h[basis]
            hyp_rows.append(
                [
                    h["hypothesis"],
                    h["variant"],
                    basis if not cid.startswith("no_recoil") else "either",
                    round(v["speed_cm_s"], 3),
                    round(v["lateral_per_stroke_cm"], 3),
                    round(v["ratio"], 3),
                    "yes" if 2.2 <= v["ratio"] <= 6.5 else "no",
                ]
            )
    ctx.add_table(
        "SC rowing speed (Table I gait, 10 strokes from rest) under each hypothesis for the "
        "paper's 2.2-6.5 x over-prediction; lateral > 0 = towards the convex side of the C "
        "(away from the link ends)",
        [
            "hypothesis",
            "variant",
            "coefficients",
            "speed [cm/s]",
            "lateral per stroke [cm]",
            "speed / robot's 2.5 cm/s",
            "in 2.2-6.5 x?",
        ],
        hyp_rows,
    )


@reproduce.material
def sc_rowing_tracking_table(ctx: Context) -> None:
    """Table: how the joints track the commanded rowing stroke."""
    row = _rowing()
    track = _tracking_runs(ctx)
    ctx.add_table(
        f"Joint tracking in the last power stroke (commanded: {_SWEEP_DEG:.0f} deg, 9 -> 39 deg, "
        f"in {row.duty * row.period:.3f} s)",
        [
            "coefficients",
            "motor",
            "achieved sweep [deg]",
            "angle at stroke end [deg]",
            "peak angle [deg]",
            "peak after [s]",
            "torque-limited fraction",
            "speed [cm/s]",
        ],
        [
            [
                b,
                m,
                round(v["achieved_sweep_deg"], 2),
                round(v["angle_at_power_stroke_end_deg"], 2),
                round(v["peak_angle_deg"], 2),
                round(v["peak_after_s"], 3),
                round(v["torque_limited_fraction"], 2),
                round(v["speed_cm_s"], 3),
            ]
            for (b, m), v in track.items()
        ],
    )


@reproduce.material
def sc_rowing_energy_table(ctx: Context) -> None:
    """Table: the energy balance of both added-mass forms."""
    energy = _energy(ctx)
    e_strokes = _energy_strokes(ctx)
    ctx.add_table(
        f"Energy balance of the rowing run ({e_strokes} strokes): residual of net joint work = "
        "change of kinetic energy + drag dissipation, and the power the paper's added-mass form "
        "injects, integrated",
        [
            "added-mass form",
            "coefficients",
            "residual [J]",
            "int sum_i omega_i (m_u - m_w) u_i w_i dt [J] (what the paper form injects)",
            "net joint work [J]",
            "residual / net work",
        ],
        [
            [
                f,
                b,
                f"{v['residual_j']:.3g}",
                f"{v['paper_form_energy_j']:.4g}",
                f"{v['net_work_j']:.4g}",
                f"{v['residual_j'] / v['net_work_j']:.2g}",
            ]
            for (f, b), v in energy.items()
        ],
    )


@reproduce.add(
    "trident.sc.rowing.speed_vs_robot",
    inputs=(TABLE1, "sec. IV-B rowing optimum and its 2.5 cm/s", "eq. 1"),
    assumptions=(COEFFICIENTS, CENTRE_OF_PRESSURE, MOTOR, DUTY),
)
def sc_rowing_speed_vs_robot(ctx: Context) -> Claim:
    """The SC model's rowing speed against the robot's, with every hypothesis for the gap."""
    sc_row = _sc_rowing(ctx)
    hyp = _hypotheses(ctx)
    track = _tracking_runs(ctx)
    energy = _energy(ctx)
    osc = _within_stroke(ctx)
    ratio = sc_row["total"].metrics["mean_speed_m_s"] / ROBOT_ROWING_SPEED
    in_range = [
        f"{h['variant']} ({b})"
        for cid, h in hyp.items()
        for b in ("total", "per_link")
        if 2.2 <= h[b]["ratio"] <= 6.5 and not (cid.startswith("no_recoil") and b == "per_link")
    ]
    best_id, best_basis = max(
        ((cid, b) for cid in hyp if not cid.startswith("no_recoil") for b in ("total", "per_link")),
        key=lambda cb: hyp[cb[0]][cb[1]]["ratio"],
    )

    def _h(cid: str, basis: str = "total") -> str:
        v = hyp[cid][basis]
        return f"{v['speed_cm_s']:.3f} cm/s ({v['ratio']:.3f} x, {v['lateral_per_stroke_cm']:+.2f} cm/stroke)"

    ek, ep = energy[("kirchhoff", "total")], energy[("paper", "total")]
    tk = track[("total", "dc")]
    tpl = track[("per_link", "dc")]
    return compare_range(
        "trident.sc.rowing.speed_vs_robot",
        paper=PAPER,
        where="sec. IV-A, Fig. 4f",
        claim="the SC model over-predicts the robot's rowing speed (2.5 cm/s) by 2.2 to 6.5 times",
        paper_value=[2.2, 6.5],
        our_value=ratio,
        unit="x robot speed",
        low=2.2,
        high=6.5,
        why_tolerance="the paper's own range",
        if_differs=lambda: (
            f"With Table I (coefficients as whole-robot totals, drag at the centroid, DC motor limit) the SC model "
            f"rows at {_h('baseline')}; per link {_h('baseline', 'per_link')}. Signs: + = towards the convex side of "
            f"the C. Each hypothesis for the gap was run (table 'under each hypothesis'): "
            f"(1) the paper's printed added-mass force -R M_a R^T p'' (no dR/dt terms, no Munk moment) gives "
            f"{_h('paper_form')} / per link {_h('paper_form', 'per_link')}; it is not energy-consistent: over "
            f"{ep['strokes']} strokes it injects {ep['paper_form_energy_j']:.4f} J "
            f"({100 * ep['paper_form_energy_j'] / ep['net_work_j']:.1f} % of the net joint work; the balance "
            f"residual is {ep['residual_j']:.4f} J against {ek['residual_j']:.1e} J for the Kirchhoff form"
            + (
                f"; compiled and numpy Newton-Euler paper-form runs agree to "
                f"{osc['paper_form_compiled_vs_numpy_m']:.0e} m over 2 strokes"
                if "paper_form_compiled_vs_numpy_m" in osc
                else ""
            )
            + "). "
            f"(2) Where drag acts: centre of pressure at 3/4 {_h('cp_0.75')}, at the outer end {_h('cp_1.0')}, "
            f"strip theory {_h('strip')}. (3) Torque path: with Table I's PD and motor limit the joints sweep "
            f"{tk['achieved_sweep_deg']:.1f} of the commanded {_SWEEP_DEG:.0f} deg in the 0.30 s power stroke with "
            f"totals ({tpl['achieved_sweep_deg']:.1f} deg per link) and overshoot to {tk['peak_angle_deg']:.1f} deg "
            f"({tpl['peak_angle_deg']:.1f}); an ideal-tracking stroke changes little: {_h('ideal_k5000')}, per link "
            f"{_h('ideal_k5000', 'per_link')}. The paper's tau_R2 bookkeeping only enters the central link's "
            f"rotation, which the mirror-symmetric stroke keeps at zero in any consistent bookkeeping (here "
            f"|theta| <= {osc['max_abs_heading_rad']:.0e} rad). (4) Slender-body added mass "
            f"(rho pi (w/2)^2 L = {1000 * P.water_density * math.pi * (P.link_width / 2) ** 2 * P.link_length:.1f} g "
            f"per link instead of Table I's {1000 * P.per_link('added_mass_transverse'):.0f} g) gives "
            f"{_h('slender_added_mass')}: the net motion needs the added-mass 'flywheel'. Referring the outer "
            f"links' added mass to their inner joint (so that Table I's m_theta_theta, measured by spinning a link "
            f"about its end, is the whole fluid inertia about the joint; cf. sec. III-C's 'link rotations about "
            f"their end points') removes most of the recoil: {_h('am_inner_joint')}, per link "
            f"{_h('am_inner_joint', 'per_link')}; with the parallel-axis m_theta_theta on top "
            f"{_h('am_inner_joint_parallel_axis')}, with strip theory {_h('am_inner_joint_strip')}. "
            f"Our own checks: reading theta_max as an amplitude gives {_h('amplitude_reading')}; the most favourable "
            f"combinations: outer-end drag + ideal tracking {_h('favourable_centroid')}, + the paper form "
            f"{_h('favourable_paper')}, + the added mass about the inner joint {_h('favourable')}. The fastest of "
            f"all runs is {hyp[best_id][best_basis]['ratio']:.2f} x ({hyp[best_id]['variant']}, {best_basis}). "
            f"Why so slow: the stroke is reciprocal and the central link, carrying as much added mass as each end "
            f"link (referred to the centroids), recoils; its lateral speed swings between {osc['vy_min_cm_s']:.1f} and "
            f"{osc['vy_max_cm_s']:+.1f} cm/s within a stroke ({osc['lateral_excursion_cm']:.1f} cm excursion) and "
            f"the net is the small rectified remainder, whose sign flips between readings. Even a body that does not "
            f"recoil at all (quasi-steady, ideal tracking, constant speed, independent of the coefficient reading and "
            f"of every mass) rows at only {hyp['no_recoil_cp_0.5']['total']['speed_cm_s']:.2f} cm/s with the drag "
            f"at the centroid, {hyp['no_recoil_strip']['total']['speed_cm_s']:.2f} cm/s with strip theory and "
            f"{hyp['no_recoil_cp_1.0']['total']['speed_cm_s']:.2f} cm/s "
            f"({hyp['no_recoil_cp_1.0']['total']['ratio']:.2f} x) with the drag at the outer end, below 2.2 x. "
            + (
                "Within 2.2-6.5 x: " + "; ".join(in_range) + ". "
                if in_range
                else "No hypothesis reproduces 2.2-6.5 x. "
            )
            + "The paper's SC speed does not follow from Table I's coefficients and stroke under eq. 1 with any "
            "centre of pressure; the 2.5 cm/s it is compared with is the sec. IV-B optimum (another pool), the "
            "robot speed of Fig. 4f itself is not given."
        ),
        sensitivity=[
            sensitivity(
                f"{COEFFICIENTS.name}; {CENTRE_OF_PRESSURE.name}; {MOTOR.name}; the Kirchhoff added-mass form",
                f"{h['variant']} ({'per-link coefficients' if b == 'per_link' else 'whole-robot coefficients'})",
                agrees=2.2 <= h[b]["ratio"] <= 6.5,
                our_value=h[b]["ratio"],
                note=f"{h[b]['speed_cm_s']:.3f} cm/s; x robot speed",
            )
            for cid, h in hyp.items()
            for b in ("total", "per_link")
            if not (cid.startswith("no_recoil") and b == "per_link")
        ],
        details={
            "speed_cm_s": {k: 100 * v.metrics["mean_speed_m_s"] for k, v in sc_row.items()},
            "hypotheses": hyp,
            "tracking": {f"{b}/{m}": v for (b, m), v in track.items()},
            "energy_balance": {f"{f}/{b}": v for (f, b), v in energy.items()},
            "within_stroke": osc,
        },
    )


# ---------------------------------------------------------------------------------------------
# SC sinusoid, turning, Reynolds number
# ---------------------------------------------------------------------------------------------


@reproduce.add(
    "trident.sc.sinusoid.rotates_sideways",
    inputs=(TABLE1, "sec. III-D sinusoid form", "eq. 1"),
    assumptions=(COEFFICIENTS, SINUSOID, CENTRE_OF_PRESSURE, MOTOR),
)
def sc_sinusoid_rotates_sideways(ctx: Context) -> Claim:
    """What the SC model does under the undulating gait."""
    ctx.step("SC sinusoid")
    sc_sin = _sc_sinusoid(ctx)

    def rot_side(r: SwimResult) -> str:
        m = r.metrics
        rotates = abs(math.degrees(m["heading_change_per_stroke_rad"])) >= 1.0
        sideways = abs(m["lateral_displacement_m"]) > abs(m["forward_displacement_m"])
        return (
            "rotates and translates sideways"
            if (rotates and sideways)
            else (("rotates" if rotates else "does not rotate") + ", " + ("sideways" if sideways else "along its axis"))
        )

    s_total, s_pl = rot_side(sc_sin["total"]), rot_side(sc_sin["per_link"])
    return compare_exact(
        "trident.sc.sinusoid.rotates_sideways",
        paper=PAPER,
        where="sec. III-E",
        claim="under the undulating gait the SC model rotates and translates sideways while turning",
        paper_value="rotates and translates sideways",
        our_value=s_total,
        note=f"per-link reading: {s_pl}",
        sensitivity=[
            sensitivity(
                COEFFICIENTS.name,
                COEFFICIENTS.alternatives[0],
                agrees=s_pl == "rotates and translates sideways",
                our_value=s_pl,
            )
        ],
        if_differs=lambda: (
            f"with whole-robot coefficients: {_fmt(sc_sin['total'])}; with per-link coefficients: "
            f"{_fmt(sc_sin['per_link'])} -> {s_pl}. (Rotation counted from 1 deg per stroke, sideways when the "
            f"lateral displacement exceeds the forward one.)"
        ),
        details={k: _summary(v) for k, v in sc_sin.items()},
    )


@reproduce.add(
    "trident.turn.pf.magnitude",
    basis="illustration",
    inputs=(TABLE1, "sec. IV-C biased sinusoid at 2 Hz"),
    assumptions=(TURN_GAITS,),
)
def turn_pf_magnitude(ctx: Context) -> Claim:
    """The PF model's biased-sinusoid turn against the robot's."""
    ctx.step("turning gaits")
    turn = _turns(ctx)
    pf_turn = math.degrees(turn["biased-sinusoid"]["pf"].metrics["heading_change_per_stroke_rad"])
    return compare_range(
        "trident.turn.pf.magnitude",
        paper=PAPER,
        where="sec. IV-C, Fig. 6b",
        claim="the PF biased-sinusoid turn (2 Hz) is two orders of magnitude above the robot's",
        paper_value="~100 x the robot's turn (robot value not given)",
        our_value=abs(pf_turn),
        unit="deg/stroke",
        low=1.0,
        high=1000.0,
        why_tolerance="the paper gives no number: 100 x a robot turn that Vicon resolves (>= 0.01 deg/stroke) and "
        "that is below the robot's sharpest turn (10 deg/stroke, the Z-turn) lies in 1..1000 deg/stroke",
        note=f"PF turns {pf_turn:+.1f} deg/stroke, SC "
        f"{math.degrees(turn['biased-sinusoid']['sc'].metrics['heading_change_per_stroke_rad']):+.2f} deg/stroke",
        if_differs=lambda: f"PF turns {pf_turn:.3g} deg per stroke",
    )


def _models_agree(ctx: Context, name: str, cid: str, claim_text: str) -> Claim:
    turn = _turns(ctx)
    hp = math.degrees(turn[name]["pf"].metrics["heading_change_per_stroke_rad"])
    hs = math.degrees(turn[name]["sc"].metrics["heading_change_per_stroke_rad"])
    agree = "same direction" if hp * hs > 0 else "opposite directions"
    return compare_exact(
        cid,
        paper=PAPER,
        where="sec. IV-C, Fig. 6c-f",
        claim=claim_text,
        paper_value="same direction",
        our_value=agree,
        note=f"PF {hp:+.2f}, SC {hs:+.2f} deg/stroke (+ counter-clockwise); gait parameters reconstructed "
        "(the paper gives none)",
        if_differs=lambda: (
            f"PF {hp:+.3f} deg/stroke, SC {hs:+.3f} deg/stroke for our reconstruction of the {name} "
            f"({GAITS.info(name).source}); the paper's gait parameters are not given, so the claim cannot be "
            f"checked against its gait"
        ),
        details={"pf_deg_per_stroke": hp, "sc_deg_per_stroke": hs},
    )


@reproduce.add(
    "trident.turn.limping.models_agree",
    basis="illustration",
    inputs=(TABLE1, "sec. IV-C 60 deg link strokes"),
    assumptions=(TURN_GAITS, COEFFICIENTS),
)
def turn_limping_models_agree(ctx: Context) -> Claim:
    """Both models turn the same way under the limping turn."""
    return _models_agree(
        ctx,
        "limping-turn",
        "trident.turn.limping.models_agree",
        "the limping turn turns the way the models predicted (both models the same way)",
    )


@reproduce.add(
    "trident.turn.z.models_agree", basis="illustration", inputs=(TABLE1,), assumptions=(TURN_GAITS, COEFFICIENTS)
)
def turn_z_models_agree(ctx: Context) -> Claim:
    """Both models turn the same way under the Z-turn (the robot turned the other way)."""
    return _models_agree(
        ctx,
        "z-turn",
        "trident.turn.z.models_agree",
        "the Z-turn turns opposite to both models' prediction (both models the same way)",
    )


@reproduce.add(
    "trident.reynolds", tags=("quick",), inputs=("sec. II robot length", "sec. IV-A 0.5 cm/s"), assumptions=(WATER,)
)
def reynolds(ctx: Context) -> Claim:
    """The Reynolds number the paper quotes."""
    re = P.total_length * 0.005 / P.kinematic_viscosity
    return compare_number(
        "trident.reynolds",
        paper=PAPER,
        where="sec. IV-A",
        claim="swimming at 0.5 cm/s corresponds to a Reynolds number of about 3e3",
        paper_value=3e3,
        our_value=re,
        unit="-",
        rel=0.2,
        why_tolerance="the paper's one significant figure ('~3x10^3')",
        note=f"with the whole robot's length {P.total_length:.2f} m and water at 25 degC (nu = 0.893e-6 m^2/s); "
        f"one link's length gives {re / 3:.0f}",
        if_differs="the Reynolds number does not follow from the robot's length",
    )


# ---------------------------------------------------------------------------------------------
# the conventions table, the notes, the figures
# ---------------------------------------------------------------------------------------------


@reproduce.material
def conventions_table(ctx: Context) -> None:
    """Table: what the open conventions change, every gait, both models."""
    ctx.step("conventions")
    rows = []
    cases: list[tuple[str, Any]] = [(name, GAITS[name]) for name in ("sinusoid", "rowing", "limping-turn", "z-turn")]
    if ctx.quick:
        cases = cases[:2]
    for gname, g in cases:
        for mapping in ("same", "mirrored"):
            gg = g.replace(mapping=mapping)
            for model in ("pf", "sc"):
                for basis, p in (("total", P), ("per_link", PL)):
                    if model == "pf" and basis == "per_link":
                        continue  # the PF model has no Table I coefficients
                    s = _summary(_run(p, gg, model, STROKES))
                    rows.append(
                        [
                            gname,
                            mapping,
                            model,
                            basis if model == "sc" else "-",
                            round(s["speed_cm_s"], 3),
                            round(s["direction_deg"], 1),
                            round(s["heading_deg_per_stroke"], 3),
                        ]
                    )
    ctx.add_table(
        "What the open conventions change (10 strokes from rest): joint mapping 'same' = equal "
        "commands bend a C, 'mirrored' = a Z; coefficients per whole robot or per link",
        ["gait", "mapping", "model", "coefficients", "speed [cm/s]", "direction [deg]", "heading [deg/stroke]"],
        rows,
    )


#: the report's notes on the conventions chosen
NOTES: tuple[str, ...] = (
    "Joint angles: joint_j = heading(link j+1) - heading(link j), counter-clockwise positive, links numbered "
    "from the head; the paper's theta_1/theta_3 are our joint_1/joint_2. Equal commands on both joints bend "
    "the body into a C ('same' mapping, our default: the rowing gait is 'biased to one side'); the 'mirrored' "
    "mapping is the other reading of the paper's joint sign and bends it into a Z.",
    "Coefficients: Table I's drag and linear added masses were measured by towing the whole robot and are "
    "labelled 'Total'; by default they are shared by the three links, the per-link reading is shown beside it.",
    "The SC equations are derived by Lagrange's equations with each link's added mass a constant diagonal "
    "tensor in its frame (Kirchhoff); the paper's F_A = -R M_a R^T p'' omits the terms in dR/dt. That printed "
    "form is available as SwimmerParams(added_mass_form='paper') for comparison; it is not energy-consistent "
    "(energy-balance table).",
    "SC rowing speed: the hypotheses table runs every reading we could find for the paper's faster SC "
    "prediction; 'ideal tracking' is a critically damped PD joint without motor limit whose stiffness is "
    "raised until the speed no longer changes (k = 500 and 5000 N m/rad); the no-recoil rows are a "
    "quasi-steady estimate (the stroke imposed exactly on a body moving at constant lateral speed), which "
    "does not depend on the coefficients' scale or on any mass.",
    "Turning gaits: the paper gives no parameters; the presets are our reconstructions (see their sources), "
    "so the turning claims check the models against each other, not against the paper's gaits.",
)


@reproduce.material
def notes(ctx: Context) -> None:
    """The conventions chosen where the paper is silent."""
    for text in NOTES:
        ctx.add_note(text)


@reproduce.material
def stroke_and_turn_figures(ctx: Context) -> None:
    """Figures: single-stroke profiles (cf. Fig. 4), yaw under the turning gaits (cf. Fig. 6)."""
    ctx.step("figures")
    pf, pf_row, sc_row, turn = _pf_sinusoid(ctx), _pf_rowing(ctx), _sc_rowing(ctx), _turns(ctx)
    fig, ax = subplots(1, 2, figsize=(10, 4))
    prof = pf[1.0].stroke_profile()
    tau = np.linspace(0, 1, prof.shape[1])
    ax[0].plot(tau, 100 * prof[-1, :, 0], label="forward")
    ax[0].plot(tau, 100 * prof[-1, :, 1], label="lateral")
    ax[0].set_xlabel("stroke phase")
    ax[0].set_ylabel("displacement [cm]")
    ax[0].set_title("PF sinusoid, one stroke (cf. Fig. 4a)")
    ax[0].legend()
    for name, r in (("PF", pf_row), ("SC total", sc_row["total"]), ("SC per link", sc_row["per_link"])):
        p = r.stroke_profile()
        ax[1].plot(tau, 100 * p[-1, :, 1], label=name)
    ax[1].set_xlabel("stroke phase")
    ax[1].set_ylabel("lateral displacement [cm]")
    ax[1].set_title("rowing, last of 10 strokes (cf. Fig. 4f)")
    ax[1].legend()
    ctx.add_figure(fig, "trident_strokes", "Single-stroke displacement profiles: PF sinusoid; rowing in both models.")
    fig, ax = subplots(1, 3, figsize=(13, 3.8))
    for a, name in zip(ax, ("biased-sinusoid", "limping-turn", "z-turn")):
        for model, r in turn[name].items():
            a.plot(r.t / r.info["period"], np.degrees(r["theta"]), label=model.upper())
        a.set_title(name)
        a.set_xlabel("strokes")
        a.set_ylabel("yaw [deg]")
        a.legend()
    ctx.add_figure(fig, "trident_turns", "Yaw of the central link under the turning gaits, both models (cf. Fig. 6).")


@reproduce.material
def hypothesis_figure(ctx: Context) -> None:
    """Figure: the SC rowing speed under each hypothesis."""
    hyp = _hypotheses(ctx)
    ids = list(hyp)
    fig, ax = subplots(figsize=(11, 0.32 * len(ids) + 1.2))
    y = np.arange(len(ids))
    signed = {
        b: [hyp[c][b]["ratio"] * math.copysign(1.0, hyp[c][b]["lateral_per_stroke_cm"]) for c in ids]
        for b in ("total", "per_link")
    }
    ax.axvspan(2.2, 6.5, color="tab:green", alpha=0.15, label="paper: 2.2-6.5 x")
    ax.axvspan(-6.5, -2.2, color="tab:green", alpha=0.05)
    ax.barh(y - 0.2, signed["total"], height=0.4, label="coefficients: totals")
    ax.barh(y + 0.2, signed["per_link"], height=0.4, label="coefficients: per link")
    ax.axvline(1.0, color="k", lw=0.8, ls=":")
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(y, [f"{hyp[c]['hypothesis'].split(' ')[0]} {hyp[c]['variant'][:64]}" for c in ids], fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel("SC rowing speed / robot's 2.5 cm/s (sign: + towards the convex side)")
    ax.set_xlim(-1.5, 7.0)
    ax.legend(fontsize=7, loc="lower right")
    ctx.add_figure(
        fig,
        "trident_rowing_hypotheses",
        "SC rowing speed under each hypothesis for the paper's 2.2-6.5 x over-prediction (Table I gait).",
    )


# ---------------------------------------------------------------------------------------------
# why the SC model rows so slowly: each hypothesis run quantitatively
# ---------------------------------------------------------------------------------------------

#: commanded sweep of the Table I rowing stroke [deg] (theta_O = 9 deg to theta_max = 39 deg)
_SWEEP_DEG = 30.0
#: PD stiffness [N m/rad] of the ideal-tracking runs in combinations (the H3 rows show k = 500 and 5000 agree)
_K_IDEAL = 500.0


def _pivot_inertia(p: SwimmerParams) -> float:
    """Inertia [kg m^2] of an outer link (body + added mass) about its inner joint, the joint held fixed."""
    mw = p.link_mass + p.per_link("added_mass_transverse")
    return mw * (0.5 * p.link_length) ** 2 + p.link_inertia + p.added_inertia


def _ideal_tracking(p: SwimmerParams, k: float) -> SwimmerParams:
    """A stiff, critically damped, unlimited PD joint: the kinematic (ideal-tracking) limit as k grows."""
    return p.replace(stiffness=k, damping=2.0 * math.sqrt(k * _pivot_inertia(p)), motor_model="none")


def _slender_added_mass(p: SwimmerParams) -> SwimmerParams:
    """Slender-body added mass of a cylinder of Table I's width: rho*pi*(w/2)^2*L across, 0 along,
    rho*pi*(w/2)^2*L^3/12 in rotation (per link), in the params' coefficient basis."""
    ma = p.water_density * math.pi * (0.5 * p.link_width) ** 2 * p.link_length
    scale = p.n_links if p.coefficient_basis == "total" else 1
    return p.replace(added_mass_transverse=scale * ma, added_mass_axial=0.0, added_inertia=ma * p.link_length**2 / 12.0)


def _no_recoil_speed(p: SwimmerParams, gait: BuehlerGait, n: int = 4000) -> float:
    """Quasi-steady rowing speed [m/s] of a body that does not recoil: the most favourable drag estimate.

    The three-link C stroke (both joints commanded alike, in phase: mirror-symmetric, so the
    motion is across the central link) is imposed exactly while the central link translates
    at a constant lateral speed V (an infinitely heavy body: no recoil, no deceleration in the
    recovery stroke, no added-mass forces). V is the root of the stroke-averaged lateral drag
    on all links (eq. 1 with ``p``'s transverse-drag model and centre of pressure; axial drag
    included). It is positive towards the convex side of the C (away from the link ends).
    With quadratic drag it does not depend on the coefficients' scale (total or per link) or
    on any mass.
    """
    from scipy.optimize import brentq

    if p.n_links != 3 or getattr(gait, "mapping", "same") != "same" or getattr(gait, "phase", 0.0) != 0.0:
        raise ValueError("the no-recoil estimate is for the in-phase C stroke of three links")
    L, T = p.link_length, gait.period
    t = (np.arange(n) + 0.5) * T / n
    bp = gait.breakpoints(T, 2)
    edges = np.concatenate([[0.0], bp, [T]])
    k = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, edges.size - 2)
    th, thd, _ = gait.evaluate(t, 2, t_piece=0.5 * (edges[k] + edges[k + 1]))
    phi, phid = th[:, 0], thd[:, 0]
    cf, cl = p.per_link("drag_axial"), p.per_link("drag_transverse")
    r = L * (np.arange(64) + 0.5) / 64  # midpoint rule for the strip integral (its kink is resolved well enough)

    def mean_force(V: float) -> float:
        # the head link's point at r from its joint moves with V y^ - r phi' n, n = (sin phi, cos phi)
        u = -V * np.sin(phi)
        if p.transverse_drag == "strip":
            w = V * np.cos(phi)[:, None] - r[None, :] * phid[:, None]
            fn = -(cl / L) * np.mean(w * np.abs(w), axis=1) * L
        else:
            w = V * np.cos(phi) - p.center_of_pressure * L * phid
            fn = -cl * w * np.abs(w)
        fy_end = cf * u * np.abs(u) * np.sin(phi) + fn * np.cos(phi)
        return float(np.mean(2.0 * fy_end - cl * V * abs(V)))

    vmax = 2.0 * L * float(np.max(np.abs(phid)))
    root: Any = brentq(mean_force, -vmax, vmax, xtol=1e-9)
    return float(root)


def _tracking(p: SwimmerParams, gait: BuehlerGait, strokes: int) -> dict[str, float]:
    """Achieved against commanded joint motion in the last power stroke."""
    sps = 500  # duty 0.22 * 500 = 110 samples: the power stroke ends on a sample
    r = _run_sampled(p, gait, strokes, sps)
    k0 = (strokes - 1) * sps
    k1 = k0 + int(round(gait.duty * sps))
    ph = np.degrees(r["joint_1"])
    tau = r["joint_torque"][k0:k1, 0]
    w = r["joint_1_rate"][k0:k1]
    hi = p.stall_torque * (1.0 - w / p.no_load_speed)
    lo = -p.stall_torque * (1.0 + w / p.no_load_speed)
    limited = (tau >= hi - 1e-9) | (tau <= lo + 1e-9) if p.motor_model == "dc" else np.zeros(tau.size, bool)
    seg = slice(k0, k0 + sps + 1)
    return {
        "achieved_sweep_deg": float(ph[k1] - ph[k0]),
        "angle_at_power_stroke_end_deg": float(ph[k1]),
        "peak_angle_deg": float(ph[seg].max()),
        "peak_after_s": float(r.t[seg][np.argmax(ph[seg])] - r.t[k0]),
        "torque_limited_fraction": float(np.mean(limited)),
        "speed_cm_s": 100 * r.metrics["mean_speed_m_s"],
    }


def _run_sampled(params: SwimmerParams, gait: Gait, strokes: int, sps: int) -> SwimResult:
    r = simulate(params, gait, model="sc", strokes=strokes, samples_per_stroke=sps)
    r.raise_for_status()
    return r


def _energy_defect(p: SwimmerParams, gait: Gait, strokes: int) -> dict[str, float]:
    """Energy balance of a run: residual of ``net work = dT + drag dissipation`` and the paper form's power."""
    r = simulate(
        p,
        gait,
        model="sc",
        strokes=strokes,
        samples_per_stroke=400,
        solver=Dopri5(rtol=1e-10, atol=1e-12, max_steps=2_000_000),
    )
    r.raise_for_status()
    n = p.n_links + 2
    q, qd = r.states[:, :n], r.states[:, n : 2 * n]
    T = kinetic_energy(p, q, qd)
    resid = (T[-1] - T[0]) + r["drag_dissipation"][-1] - r["net_work"][-1]
    psp = paper_form_power(p, q, qd)
    e_sp = float(np.sum(0.5 * (psp[1:] + psp[:-1]) * np.diff(r.t)))
    return {
        "residual_j": float(resid),
        "paper_form_energy_j": e_sp,
        "net_work_j": float(r["net_work"][-1]),
        "positive_work_j": float(r["positive_work"][-1]),
        "strokes": strokes,
    }


def _rowing_hypotheses(P: SwimmerParams, PL: SwimmerParams, row: BuehlerGait, strokes: int) -> dict[str, Any]:
    """Speeds of the Table I rowing stroke under each hypothesis, both coefficient readings."""
    amp_gait = row.replace(theta_offset=row.theta_offset - row.theta_max, theta_max=row.theta_offset + row.theta_max)
    cases = [
        # (id, hypothesis, variant, params transform, gait)
        ("baseline", "H0 as built", "Kirchhoff added mass, drag at the centroid, DC motor", lambda p: p, row),
        (
            "paper_form",
            "H1 paper's added-mass force",
            "F_A = -R M_a R^T p'' (no dR/dt terms)",
            lambda p: p.replace(added_mass_form="paper"),
            row,
        ),
        (
            "paper_form_ideal",
            "H1 paper's added-mass force",
            "... with ideal tracking",
            lambda p: _ideal_tracking(p.replace(added_mass_form="paper"), _K_IDEAL),
            row,
        ),
        (
            "cp_0.75",
            "H2 where drag acts",
            "centre of pressure at 3/4 of the link",
            lambda p: p.replace(center_of_pressure=0.75),
            row,
        ),
        (
            "cp_1.0",
            "H2 where drag acts",
            "centre of pressure at the outer end",
            lambda p: p.replace(center_of_pressure=1.0),
            row,
        ),
        (
            "strip",
            "H2 where drag acts",
            "strip theory along the link",
            lambda p: p.replace(transverse_drag="strip"),
            row,
        ),
        (
            "strip_paper",
            "H2 where drag acts",
            "strip theory + paper's added-mass force",
            lambda p: p.replace(transverse_drag="strip", added_mass_form="paper"),
            row,
        ),
        (
            "no_motor_limit",
            "H3 torque path",
            "PD without the motor limit",
            lambda p: p.replace(motor_model="none"),
            row,
        ),
        (
            "ideal_k500",
            "H3 torque path",
            "ideal tracking (critically damped PD, k = 500 N m/rad)",
            lambda p: _ideal_tracking(p, 500.0),
            row,
        ),
        (
            "ideal_k5000",
            "H3 torque path",
            "ideal tracking (k = 5000 N m/rad)",
            lambda p: _ideal_tracking(p, 5000.0),
            row,
        ),
        (
            "slender_added_mass",
            "H4 added-mass magnitude",
            "slender-body added mass rho pi (w/2)^2 L",
            _slender_added_mass,
            row,
        ),
        (
            "slender_added_mass_cp_1.0",
            "H4 added-mass magnitude",
            "... with the centre of pressure at the outer end",
            lambda p: _slender_added_mass(p).replace(center_of_pressure=1.0),
            row,
        ),
        (
            "am_inner_joint",
            "H4 added-mass origin",
            "outer links' added mass about their inner joint (m_theta_theta = the spin-down value about the joint)",
            lambda p: p.replace(added_mass_origin="inner_joint"),
            row,
        ),
        (
            "am_inner_joint_parallel_axis",
            "H4 added-mass origin",
            "... and m_theta_theta + m_LL (L/2)^2 about it",
            lambda p: p.replace(
                added_mass_origin="inner_joint",
                added_inertia=p.added_inertia + p.per_link("added_mass_transverse") * (0.5 * p.link_length) ** 2,
            ),
            row,
        ),
        (
            "am_inner_joint_strip",
            "H4 added-mass origin",
            "... about the inner joint, with strip theory",
            lambda p: p.replace(added_mass_origin="inner_joint", transverse_drag="strip"),
            row,
        ),
        (
            "amplitude_reading",
            "H5 gait reading",
            "theta_max as an amplitude about theta_O: -30 .. 48 deg",
            lambda p: p,
            amp_gait,
        ),
        (
            "favourable_centroid",
            "H6 most favourable combination",
            "outer-end drag + ideal tracking",
            lambda p: _ideal_tracking(p.replace(center_of_pressure=1.0), _K_IDEAL),
            row,
        ),
        (
            "favourable_paper",
            "H6 most favourable combination",
            "outer-end drag + ideal tracking + paper form",
            lambda p: _ideal_tracking(p.replace(center_of_pressure=1.0, added_mass_form="paper"), _K_IDEAL),
            row,
        ),
        (
            "favourable",
            "H6 most favourable combination",
            "outer-end drag + ideal tracking + added mass about the inner joint",
            lambda p: _ideal_tracking(p.replace(center_of_pressure=1.0, added_mass_origin="inner_joint"), _K_IDEAL),
            row,
        ),
    ]
    out: dict[str, Any] = {}
    for cid, hyp, variant, fn, g in cases:
        speeds: dict[str, dict[str, float]] = {}
        for basis, base in (("total", P), ("per_link", PL)):
            r = _run(fn(base), g, "sc", strokes)
            speeds[basis] = {
                "speed_cm_s": 100 * r.metrics["mean_speed_m_s"],
                "lateral_per_stroke_cm": 100 * r.metrics["lateral_displacement_m"] / strokes,
                "ratio": r.metrics["mean_speed_m_s"] / ROBOT_ROWING_SPEED,
            }
        out[cid] = {"hypothesis": hyp, "variant": variant, **speeds}
    for cid, variant, p in (
        ("no_recoil_cp_0.5", "drag at the centroid", P),
        ("no_recoil_cp_0.75", "centre of pressure at 3/4", P.replace(center_of_pressure=0.75)),
        ("no_recoil_cp_1.0", "centre of pressure at the outer end", P.replace(center_of_pressure=1.0)),
        ("no_recoil_strip", "strip theory", P.replace(transverse_drag="strip")),
    ):
        v = _no_recoil_speed(p, row)
        rec = {
            "speed_cm_s": 100 * abs(v),
            "lateral_per_stroke_cm": 100 * v * row.period,
            "ratio": abs(v) / ROBOT_ROWING_SPEED,
        }
        out[cid] = {
            "hypothesis": "H7 quasi-steady, no recoil (upper estimate)",
            "variant": variant + "; ideal tracking, constant body speed",
            "total": rec,
            "per_link": rec,
        }
    return out


# ---------------------------------------------------------------------------------------------
# geometric mechanics: the PF model's propulsion as loops in shape space (docs/guides/geometry.md)
# ---------------------------------------------------------------------------------------------

_GEOMETRY_GUIDE = "docs/guides/geometry.md"
_LOOPS = "sec. V: 'forward motion in the PF model ... consist[s] of forming loops in the shape space'"


def _geometry(ctx: Context) -> dict[str, Any]:
    """Connection and curvature (body and minimum-perturbation frames), Stokes vs integration per paper gait."""

    def compute() -> dict[str, Any]:
        body = geo.connection_field(P, n=60 if ctx.quick else 100)
        mp = geo.minimum_perturbation(body)
        gaits = {n: GAITS[n] for n in geo.PAPER_GAITS}
        return {
            "body": body,
            "mp": mp,
            "rows_body": geo.stokes_vs_simulation(P, gaits, samples=2000),
            "rows_mp": geo.stokes_vs_simulation(P, gaits, frame=mp, samples=2000),
        }

    return ctx.memo("geometry", compute)


@reproduce.add(
    "trident.geometry.pf.loops",
    basis="illustration",
    inputs=(TABLE1, "sec. III-A PF model", _LOOPS),
    assumptions=(SINUSOID,),
)
def geometry_pf_loops(ctx: Context) -> Claim:
    """The PF sinusoid's displacement per stroke is the curvature its shape loop encloses (Stokes' theorem)."""
    ctx.step("geometry: connection, curvature, Stokes estimates")
    g = _geometry(ctx)
    row = next(r for r in g["rows_mp"] if r["name"] == "sinusoid")
    body = next(r for r in g["rows_body"] if r["name"] == "sinusoid")
    sim, est = row["simulated"]["x_m"], row["stokes"]["x_m"]
    return compare_number(
        "trident.geometry.pf.loops",
        paper=PAPER,
        where="sec. V (the PF model's propulsion), Fig. 4a",
        claim="the PF model moves by forming loops in shape space: one sinusoid stroke's forward displacement is "
        "the constraint curvature integrated over the area its loop encloses",
        paper_value=100 * sim,
        our_value=100 * est,
        unit="cm per stroke",
        rel=0.05,
        why_tolerance="Stokes' theorem is exact to second order in the loop's size; the third-order remainder of the "
        "39 deg loop, in minimum-perturbation coordinates, is expected at a few per cent (the paper states the "
        "mechanism, not a number: the reference value is the integrated PF model)",
        note=f"minimum-perturbation frame; in the central link's frame the estimate is "
        f"{100 * body['stokes']['x_m']:.2f} cm against {100 * body['simulated']['x_m']:.2f} cm "
        f"(error {100 * body['error_m']:.2f} cm, vs {100 * row['error_m']:.2f} cm)",
        if_differs=lambda: f"Stokes {100 * est:.3f} cm, integrated {100 * sim:.3f} cm per stroke",
        details={"rows_mp": [{k: v for k, v in r.items() if k != "loop"} for r in g["rows_mp"]]},
    )


@reproduce.add(
    "trident.geometry.pf.rowing_encloses_nothing",
    basis="illustration",
    inputs=(TABLE1, "sec. IV-B rowing optimum", _LOOPS),
    assumptions=(DUTY,),
)
def geometry_rowing_encloses_nothing(ctx: Context) -> Claim:
    """The in-phase rowing stroke encloses no area in shape space, so the PF model cannot move under it."""
    g = _geometry(ctx)
    row = next(r for r in g["rows_body"] if r["name"] == "rowing")
    return compare_number(
        "trident.geometry.pf.rowing_encloses_nothing",
        paper=PAPER,
        where="sec. IV-B, Fig. 4f",
        claim="the PF model predicts no net motion for the rowing gait because its loop encloses no area",
        paper_value=0.0,
        our_value=100 * row["stokes"]["x_m"],
        unit="cm per stroke",
        abs=1e-6,
        why_tolerance="a retraced line encloses exactly zero area: only rounding remains",
        note=f"integrated PF model: {100 * row['simulated']['x_m']:.2g} cm per stroke",
        if_differs="the rowing loop encloses area",
    )


@reproduce.material
def geometry_figure(ctx: Context) -> None:
    """Figure: the PF model's curvature maps with the paper's gaits on them; table: Stokes vs integration."""
    g = _geometry(ctx)
    mp = g["mp"]
    fig = plot_geometry(mp.field, {r["name"]: r["loop"] for r in g["rows_mp"]})
    ctx.add_figure(
        fig,
        "trident_geometry",
        "PF model, minimum-perturbation frame: connection vector fields (top) and constraint curvature "
        "with the paper's gaits (bottom); one stroke's displacement is the curvature the loop encloses.",
    )
    rows = []
    for b, m in zip(g["rows_body"], g["rows_mp"]):
        rows.append(
            [
                b["name"],
                f"{100 * b['stokes']['x_m']:.3f} / {100 * b['simulated']['x_m']:.3f}",
                f"{100 * b['error_m']:.3g}",
                f"{100 * m['stokes']['x_m']:.3f} / {100 * m['simulated']['x_m']:.3f}",
                f"{100 * m['error_m']:.3g}",
                f"{math.degrees(b['stokes']['theta_rad']):.3f} / {math.degrees(b['simulated']['theta_rad']):.3f}",
            ]
        )
    ctx.add_table(
        "PF model, one stroke: Stokes estimate vs integration (body frame; minimum-perturbation frame)",
        ["gait", "body x [cm] Stokes / PF", "error [cm]", "min.-pert. x [cm]", "error [cm]", "heading [deg]"],
        rows,
    )


# ---------------------------------------------------------------------------------------------
# the MuJoCo ellipsoid-fluid model of the same robot (issue #13)
# ---------------------------------------------------------------------------------------------

MUJOCO_FIT = Assumption(
    "the MuJoCo model's fluidcoef are the ones fitted to the SC model "
    "(aquarom.swimmer.mujoco_fit.SC_FIT_FLUIDCOEF; link ellipsoid with Table I's m_LL and m_theta_theta)",
    _README + ": The MuJoCo model (ellipsoid fluid)",
)


def _mujoco_effect(ctx: Context) -> dict[str, Any]:
    from . import mujoco_fit as mf
    from .mujoco_model import MujocoFluid

    def compute() -> dict[str, Any]:
        fl = MujocoFluid.from_params(P).with_fluidcoef(mf.SC_FIT_FLUIDCOEF)
        return mf.added_mass_effect(P, mf.FIT_GAITS, fluid=fl, strokes=2 if ctx.quick else 5)

    return ctx.memo("mujoco.added_mass_effect", compute)


@reproduce.add(
    "trident.mujoco.added_mass_effect",
    basis="illustration",
    inputs=(TABLE1,),
    assumptions=(COEFFICIENTS, TURN_GAITS, MUJOCO_FIT),
)
def mujoco_added_mass_effect(ctx: Context) -> Claim:
    """MuJoCo's ellipsoid model of Trident (added-mass acceleration missing) against the SC model with the same added mass."""
    ctx.step("MuJoCo ellipsoid model")
    eff = _mujoco_effect(ctx)
    rows = eff["rows"]

    def rel(mode: str) -> float:
        return max(abs(r[f"{mode}_speed_diff_m_s"]) / max(abs(r["sc_speed_m_s"]), 1e-4) for r in rows)

    worst_fluid, worst_inertia = rel("mujoco_fluid"), rel("mujoco_inertia")

    def text() -> str:
        parts = [
            f"{r['gait']}: SC {100 * r['sc_speed_m_s']:.2f} cm/s {math.degrees(r['sc_turn_per_stroke_rad']):+.2f} "
            f"deg/stroke; MuJoCo as is {100 * r['mujoco_fluid_speed_m_s']:.2f} cm/s "
            f"{math.degrees(r['mujoco_fluid_turn_per_stroke_rad']):+.2f} deg/stroke; with the added mass in the "
            f"inertia {100 * r['mujoco_inertia_speed_m_s']:.2f} cm/s "
            f"{math.degrees(r['mujoco_inertia_turn_per_stroke_rad']):+.2f} deg/stroke"
            for r in rows
        ]
        return (
            "; ".join(parts)
            + f". Worst speed difference: as is {100 * worst_fluid:.0f} %, added mass in "
            + (f"the inertia {100 * worst_inertia:.0f} %.")
        )

    return compare_number(
        "trident.mujoco.added_mass_effect",
        paper=PAPER,
        where="sec. III (the SC model; MuJoCo's ellipsoid model is not in the paper)",
        claim="MuJoCo's ellipsoid fluid model of the robot (fluidcoef fitted to the SC model, its added-mass "
        "acceleration not applied: MuJoCo issue #3452) predicts the SC model's speed with the same added mass "
        "on every gait preset",
        paper_value=0.0,
        our_value=100 * worst_fluid,
        unit="% (largest speed difference over the gait presets)",
        abs=20.0,
        why_tolerance="two reduced-order models of one robot are counted as agreeing within 20 % of the speed",
        note=text(),
        if_differs=text,
        details=eff,
    )


@reproduce.material
def mujoco_effect_table(ctx: Context) -> None:
    """Table: per gait preset, SC vs MuJoCo as is vs MuJoCo with the added mass in the inertia."""
    eff = _mujoco_effect(ctx)
    ctx.add_table(
        f"MuJoCo ellipsoid model vs SC with the same added mass ({eff['strokes']} strokes from rest; fluidcoef "
        + ", ".join(f"{k} {v:.3g}" for k, v in eff["fluidcoef"].items())
        + ")",
        [
            "gait",
            "SC [cm/s]",
            "MuJoCo as is [cm/s]",
            "MuJoCo, added mass in inertia [cm/s]",
            "SC turn [deg/stroke]",
            "as is",
            "in inertia",
        ],
        [
            [
                r["gait"],
                f"{100 * r['sc_speed_m_s']:.3f}",
                f"{100 * r['mujoco_fluid_speed_m_s']:.3f}",
                f"{100 * r['mujoco_inertia_speed_m_s']:.3f}",
                f"{math.degrees(r['sc_turn_per_stroke_rad']):+.3f}",
                f"{math.degrees(r['mujoco_fluid_turn_per_stroke_rad']):+.3f}",
                f"{math.degrees(r['mujoco_inertia_turn_per_stroke_rad']):+.3f}",
            ]
            for r in eff["rows"]
        ],
    )
