"""``aquarom reproduce quadruped``: the paper's numbers (sections 2-5) beside ours.

Paper: Pérez Bayas et al., "Method to Develop Legs for Underwater Robots",
Sensors 22 (2022) 8462 (``shared/papers/underwater-quadruped-5r-legs.txt``,
:data:`aquarom.refs.QUADRUPED`). The whole-robot multibody results (Fig. 9's torques
as dynamic peaks, the 0.2 m/s walking speed) belong to issue #6
(:mod:`aquarom.quadruped.multibody.reproduce`); here: the leg, the seabed, the
actuators, the PWM map and the joint loop.

Each claim is a small function registered in :data:`CLAIMS` (an
:class:`~aquarom.claims.ClaimRegistry`); computations several claims share go
through ``ctx.memo``. :data:`reproduce` is the registry itself, the provider
``aquarom reproduce quadruped`` loads (``aquarom reproduce quadruped.eq7.f_limit``
runs one claim).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import refs
from ..claims import (
    Assumption,
    Calibrated,
    Claim,
    ClaimRegistry,
    Context,
    compare_exact,
    compare_number,
    compare_range,
    inconsistent,
    sensitivity,
)
from ..results import SimResult
from . import actuator as act
from . import fivebar as fb
from . import gait as gt
from . import joint as jt
from . import penetration as pen
from . import pwm as pw
from . import soil as so
from .plotting import (
    plot_envelope,
    plot_joint_trajectory,
    plot_mechanism,
    plot_penetration,
    plot_pwm_maps,
    plot_tracking,
    plot_workspace,
)

__all__ = ["CLAIMS", "reproduce"]

PAPER = refs.QUADRUPED.file
DEG = math.pi / 180.0
#: one leg's share of the robot's weight (paper section 3.1) [N]
W_LEG = 47.175

CLAIMS = ClaimRegistry(
    "quadruped",
    title="Seabed quadruped legs: 5R kinematics, seabed contact, actuators, joint control",
    paper=refs.QUADRUPED,
)
#: the provider the reproduction runner loads (``aquarom.quadruped.reproduce:reproduce``)
reproduce = CLAIMS


def _f(x: float, n: int = 4) -> float:
    return float(f"{x:.{n}g}")


# -----------------------------------------------------------------------------
# shared computations (once per run, through ctx.memo)
# -----------------------------------------------------------------------------
def _workspace(ctx: Context) -> fb.Workspace:
    return ctx.memo("quadruped:workspace", lambda: fb.workspace(fb.PAPER_LEG, 161 if ctx.quick else 241))


def _home(ctx: Context) -> np.ndarray:
    return ctx.memo("quadruped:home", lambda: fb.home_pose(fb.PAPER_LEG))


def _symmetric_points() -> tuple[fb.LegGeometry, np.ndarray]:
    sym = fb.LEG_PRESETS["symmetric"]
    wss = fb.workspace(sym, 81)
    return sym, wss.P[wss.valid & (wss.margin > 0.05)]


def _table3_home(ctx: Context) -> SimResult:
    return ctx.memo("quadruped:r_home", lambda: gt.joint_trajectory(fb.PAPER_LEG, gt.TRAJECTORY_PRESETS["table3-home"]))


def _walk(ctx: Context) -> tuple[SimResult, np.ndarray]:
    """The walk-demo joint trajectory and its quasi-static stance torques (stance carries W_leg)."""

    def compute() -> tuple[SimResult, np.ndarray]:
        walk = gt.TRAJECTORY_PRESETS["walk-demo"]
        r_walk = gt.joint_trajectory(fb.PAPER_LEG, walk, walk.times(1.0, dt=0.004))
        return r_walk, gt.stance_torques(fb.PAPER_LEG, r_walk, W_LEG)

    return ctx.memo("quadruped:walk", compute)


def _penetration(ctx: Context) -> tuple[SimResult, pen.Table1Metrics]:
    def compute() -> tuple[SimResult, pen.Table1Metrics]:
        r = pen.simulate_penetration(duration=3.0, dt=1e-3 if ctx.quick else 5e-4)
        return r, pen.table1_metrics(r)

    return ctx.memo("quadruped:penetration", compute)


def _motor() -> act.MotorParams:
    return act.MOTOR_PRESETS["bluerobotics-table4"]


def _gearbox_output() -> dict[str, float]:
    return act.gearbox_output(_motor(), act.PAPER_GEARBOX)


def _joint_runs(ctx: Context) -> tuple[dict[str, SimResult], dict[str, dict[str, float]]]:
    """Table 6's setpoints through the loop: eq. 9 feedforward, table feedforward, no dead band; MSEs."""

    def compute() -> tuple[dict[str, SimResult], dict[str, dict[str, float]]]:
        cycles = 1.0 if ctx.quick else 2.0
        poly, motor = pw.PAPER_PWM_MAP, _motor()
        no_dead_band = jt.PAPER_DRIVE.replace(**{"motor.dead_band_us": 0.0})
        runs: dict[str, SimResult] = {}
        mses: dict[str, dict[str, float]] = {}
        for j in ("q1", "q2"):
            sp = jt.TABLE6_SETPOINTS[j]
            g = jt.PID_PRESETS[f"paper-{j}"]
            runs[j] = jt.simulate_joint(jt.PAPER_DRIVE, sp, gains=g, cycles=cycles, command_map=poly).raise_for_status()
            runs[j + "_table"] = jt.simulate_joint(
                jt.PAPER_DRIVE, sp, gains=g, cycles=cycles, command_map=pw.table_pwm_map()
            ).raise_for_status()
            runs[j + "_nodb"] = jt.simulate_joint(
                no_dead_band,
                sp,
                gains=g,
                cycles=cycles,
                command_map=poly,
                plant_map=pw.table_pwm_map(motor=motor.replace(dead_band_us=0.0)),
            ).raise_for_status()
            mses[j] = {u: jt.tracking_mse(runs[j], unit=u) for u in ("rad", "rev", "deg", "motor_rad")}
        return runs, mses

    return ctx.memo("quadruped:joint_runs", compute)


# -----------------------------------------------------------------------------
# the section's notes (first in the report)
# -----------------------------------------------------------------------------
@CLAIMS.material
def conventions_notes(ctx: Context) -> None:
    """The derived leg, the contact laws and the joint loop, in three paragraphs."""
    ctx.add_note(
        "Derived leg (fivebar.py, figure quadruped_mechanism): leg frame with origin O at the middle of the base A1-A2, x from A1 "
        "to A2, y up; q_i = angle of crank i from +x, counter-clockwise (the paper's Q_i = -q_i mod 2 pi). Two cranks L1 = 150 mm "
        "and two couplers L2 = 150 mm ('four links L_i = 150 mm, i = 1, 2'), the couplers meet at E; the foot P is on coupler 1 "
        "produced beyond E by L3 = 300 mm (our reading of 'one link L3 = 300 mm'); L0 of eq. 3 = L_B/2. Knees 'in' is the working "
        "mode of the corrected eqs. 3-6; E below the line B1-B2. Home stance point: the best-conditioned symmetric pose with the "
        "cranks hanging, (0.080, -0.434) m."
    )
    ctx.add_note(
        "Seabed contact (soil.py) follows the Simscape Multibody Contact Forces Library: linear k x + c xdot (damping only while "
        "pressing in), a nonlinear k x^e + c step(x) xdot, and the Stick-Slip Continuous friction law (mu rises linearly to mu_s "
        "at the 0.001 m/s threshold and falls to mu_k by 1.5 v_th -- our reading of the library's figure, a parameter). Literature "
        "soil presets are marked as such with their sources."
    )
    ctx.add_note(
        "Joint loop (joint.py): eq. 9 (or the table map) converts the setpoint's motor speed to a feedforward PWM; the PID on the "
        "motor-angle error adds a PWM offset (the paper's gains read as us per motor degree); the ESC is a black box with the "
        "table's PWM -> speed map, a +-25 us dead band, 1100-1900 us saturation and a 0.03 s first-order speed lag (assumptions)."
    )


# -- provenance: our readings where the paper is silent ----------------------------------------
_README = "docs/guides/quadruped.md"
LEG = Assumption(
    "foot P on coupler 1 produced beyond E by L3 = 300 mm (our reading of 'one link L3'), knees in, L0 = L_B/2",
    _README + ": Mechanism",
)
HOME = Assumption(
    "Table 3's signals run about our home stance point (about O they lie outside the workspace)", _README + ": Gait"
)
WALK_DEMO = Assumption("our walk-demo trajectory (80 mm stride) for the stance loads", _README + ": Gait")
TIP = Assumption(
    "the tip area is the circle of radius R/2 (the plane depth R/2 of section 3.2)", "claim quadruped.sec3.tip_area"
)
LOAD_FREQUENCY = Assumption(
    "the load of Table 1 varies at the 4 rad/s of section 3.2", "claim quadruped.table1.t_between"
)
ESC = Assumption(
    "ESC 1100-1900 us with a +-25 us dead band, a 0.03 s motor speed lag, a 0.01 s loop period",
    _README + ": Actuators, PID loop",
    ("no dead band", "the table map's dead-band-aware feedforward"),
)
MSE_UNIT = "quadruped MSE unit: rev^2 of the joint (of rad^2, deg^2, rev^2 of the joint, rad^2 at the motor)"
TABLE2 = "Table 2 (firm mud: k, c, friction)"
#: the MSE's unit is chosen as the one that lands on the paper's order of magnitude: a calibration to that figure
CAL_MSE = {
    j: Calibrated(
        MSE_UNIT,
        (f"quadruped.fig{fig}.mse_{j}",),
        f"Fig. {fig}, section 5 (MSE {pv:g}, no unit given)",
        "aquarom.quadruped.reproduce._mse_claim: the unit that lands on the paper's order of magnitude",
    )
    for j, fig, pv in (("q1", 17, 1.743e-7), ("q2", 18, 5.4184e-7))
}
GEOMETRY = "section 2.1 link lengths (L1 = L2 = 150 mm, L3 = 300 mm, L_B)"


# -----------------------------------------------------------------------------
# the leg (section 2, Table 3, Figs. 8-9)
# -----------------------------------------------------------------------------
@CLAIMS.add("quadruped.leg.links_close", inputs=(GEOMETRY,), assumptions=(LEG,))
def leg_links_close(ctx: Context) -> Claim:
    geom, ws = fb.PAPER_LEG, _workspace(ctx)
    b = ws.bounds()
    return compare_exact(
        "quadruped.leg.links_close",
        paper=PAPER,
        where="section 2.1",
        claim="the 5R leg with L1 = L2 = 150 mm and L_B = 380 mm closes (both chains reach a common distal joint E)",
        paper_value=True,
        our_value=bool(2 * (geom.crank_length + geom.coupler_length) > geom.base_length),
        note=f"reach of each chain 0.30 m, half base 0.19 m; the foot workspace spans x {b['x_min']:.3f}..{b['x_max']:.3f} m, "
        f"y {b['y_min']:.3f}..{b['y_max']:.3f} m, area {ws.area():.4f} m^2",
    )


@CLAIMS.add("quadruped.eq3_6.corrected_match_ik", inputs=("eqs. 3-6", GEOMETRY), assumptions=(LEG,))
def eq3_6_corrected(ctx: Context) -> Claim:
    # eqs. 3-6 corrected == our IK of the symmetric five-bar (foot at E), Q = -q
    sym, pts = _symmetric_points()
    qs = fb.inverse_kinematics(sym, pts)
    corr = fb.paper_printed_ik(pts[:, 0], pts[:, 1], sym, variant="corrected")
    dev = float(np.max(np.abs(np.angle(np.exp(1j * (corr["Q"] - fb.to_paper_angles(qs)))))))
    return compare_number(
        "quadruped.eq3_6.corrected_match_ik",
        paper=PAPER,
        where="eqs. 3-6",
        claim="eqs. 3-6 with '2 +' read as '2 L1', atan as atan2 and 180 as pi are the inverse kinematics of the five-bar's "
        "distal joint E (max deviation from our derivation over the workspace)",
        paper_value=0.0,
        our_value=dev,
        unit="rad",
        abs=1e-9,
        why_tolerance="round-off: two closed forms of the same law of cosines",
        note=f"over {pts.shape[0]} workspace points; the paper's Q_i are our q_i measured clockwise (Q = -q mod 2 pi), "
        "and the '+' in Q1 = -beta1 - alpha1 selects the knees-in working mode",
    )


@CLAIMS.add("quadruped.eq3.typo", inputs=("eq. 3", GEOMETRY))
def eq3_typo(ctx: Context) -> Claim:
    # the printed eq. 3 ("2 +") evaluated alone (on the corrected E, i.e. without eqs. 1-2)
    sym, pts = _symmetric_points()
    L1, L2, L0 = sym.crank_length, sym.coupler_length, sym.base_length / 2
    d2 = (L0 + pts[:, 0]) ** 2 + pts[:, 1] ** 2
    arg_printed = (L1**2 + d2 - L2**2) / (2 + L1 * np.sqrt(d2))
    arg_true = (L1**2 + d2 - L2**2) / (2 * L1 * np.sqrt(d2))
    alpha_err = float(np.max(np.abs(np.arccos(arg_printed) - np.arccos(arg_true))))
    return inconsistent(
        "quadruped.eq3.typo",
        paper=PAPER,
        where="eq. 3",
        claim="alpha_i = acos((L1^2 + d^2 - L2^2) / (2 + L1 d)) as printed",
        paper_value="denominator 2 + L1 d",
        our_value=_f(alpha_err),
        unit="rad",
        explanation=(
            f"the law of cosines needs 2 L1 d; with '2 +' the acos argument stays below {float(arg_printed.max()):.3f} "
            f"for every reachable point, so the printed formula always returns an angle, but it is wrong by up to "
            f"{alpha_err:.3f} rad ({alpha_err / DEG:.1f} deg) over the workspace; eq. 4 also needs atan2 "
            "(plain atan puts E in the wrong quadrant wherever L0 +- E_x < 0) and eq. 6 adds 180 (degrees) to angles in rad"
        ),
        details={"max_alpha_error_rad": alpha_err, "max_printed_acos_argument": float(arg_printed.max())},
    )


@CLAIMS.add("quadruped.eq1_2.E_unreachable", inputs=("eqs. 1-2", "Table 3 bias", GEOMETRY))
def eq1_2_unreachable(ctx: Context) -> Claim:
    # eqs. 1-2 at Table 3's bias
    geom = fb.PAPER_LEG
    e_pr = fb.paper_printed_ik(-6.8e-4, -1.2e-3, geom, variant="printed")
    E = np.asarray(e_pr["E"], dtype=float)
    dA1 = float(np.linalg.norm(E - geom.joints[0]))
    dA2 = float(np.linalg.norm(E - geom.joints[1]))
    return inconsistent(
        "quadruped.eq1_2.E_unreachable",
        paper=PAPER,
        where="eqs. 1-2, Table 3",
        claim="E_x = -0.7 x + 0.517 L3, E_y = -0.7 y - 0.85 L3 gives the distal joint E for the Table 3 foot targets",
        paper_value="E on both chains",
        our_value=_f(dA1),
        unit="m",
        explanation=(
            f"at Table 3's bias (x, y) = (-0.68, -1.2) mm eqs. 1-2 give E = ({E[0]:.4f}, {E[1]:.4f}) m, "
            f"{dA1:.4f} m from A1 = (-L_B/2, 0), beyond the chain's reach L1 + L2 = 0.30 m (and {dA2:.4f} m from A2); "
            "the affine map is not length-preserving (|E - P| changes with P), so it cannot describe a rigid foot "
            "link of length L3; (0.517, 0.85) is nearly a unit vector (norm 0.995): L3 times a fixed direction, "
            "a linearisation around one pose at best. The printed eq. 3 hides this: its '2 +' keeps the acos "
            f"argument in range ({float(e_pr['alpha'][0]):.3f} rad for alpha_1)"
        ),
        details={"E_m": E.tolist(), "dist_A1_m": dA1, "dist_A2_m": dA2, "printed_Q": np.asarray(e_pr["Q"]).tolist()},
    )


@CLAIMS.add("quadruped.table3.in_workspace", inputs=("Table 3", GEOMETRY), assumptions=(LEG,))
def table3_in_workspace(ctx: Context) -> Claim:
    # Table 3 targets about O
    geom, home = fb.PAPER_LEG, _home(ctx)
    sym = fb.LEG_PRESETS["symmetric"]
    t3 = gt.TABLE3
    t3pts = t3.position(t3.times())
    reach = fb.reachable(geom, t3pts)
    near = fb.nearest_reachable(geom, t3.position(0.0))
    sym_ok = bool(fb.reachable(sym, t3pts).all())
    sym_knee = fb.leg_pose(sym, fb.inverse_kinematics(sym, t3.position(0.0))).B1 if sym_ok else None
    return compare_exact(
        "quadruped.table3.in_workspace",
        paper=PAPER,
        where="Table 3, section 4.1",
        claim="the Table 3 foot signals about the base origin O stay inside the workspace, away from singular positions",
        paper_value=True,
        our_value=bool(reach.all()),
        if_differs=(
            f"{int((~reach).sum())} of {reach.size} samples are unreachable: the targets lie within 1.3 mm of O, the "
            f"middle of the base link, which the foot of the paper leg (foot {geom.foot_length * 1e3:g} mm beyond E) never "
            f"reaches (nearest reachable point ({near[0]:.3f}, {near[1]:.3f}) m, "
            f"{np.linalg.norm(near - t3.position(0.0)):.3f} m away). With the foot at E (symmetric five-bar) they "
            + (
                f"are reachable, but only with E on the base line and the knees raised {sym_knee[1] * 1e3:.0f} mm above it"
                if sym_knee is not None
                else "are unreachable too"
            )
            + f". We run Table 3's signals about our home stance point ({home[0]:.3f}, {home[1]:.3f}) m instead "
            "(preset table3-home)"
        ),
        details={"home_m": home.tolist(), "nearest_m": near.tolist(), "reachable_with_foot_at_E": sym_ok},
    )


@CLAIMS.add(
    "quadruped.table3.speed", inputs=("Table 3 x amplitude", "section 3.2 omega = 4 rad/s", "section 4.1 0.2 m/s")
)
def table3_speed(ctx: Context) -> Claim:
    t3 = gt.TABLE3
    v_impl = gt.implied_speed(t3)
    return compare_number(
        "quadruped.table3.speed",
        paper=PAPER,
        where="section 4.1",
        claim="the Table 3 signals (4 rad/s) give the dog-like gait at V = 0.2 m/s",
        paper_value=0.2,
        our_value=v_impl,
        unit="m/s",
        rel=0.25,
        why_tolerance="the walking speed of a multibody gait; a no-slip stance gives stride/period to within the duty-factor effect",
        if_differs=(
            f"the x amplitude 0.42 mm gives a stride of {gt.stride_length(t3) * 1e3:.2f} mm per {t3.period:.3f} s cycle, "
            f"{v_impl:.3g} m/s without slip ({0.2 / v_impl:.0f} x short of 0.2 m/s); 0.2 m/s at 4 rad/s needs a "
            f"{0.2 * t3.period * 1e3 / 2:.0f} mm x amplitude. Issue #6 (the multibody robot) measures the body speed"
        ),
    )


def _omega2_amplitude(scale: float, home: np.ndarray) -> float:
    """Half the peak-to-peak omega_2 [rad/s] along Table 3's signals about home with the amplitudes scaled."""
    tr = gt.FootTrajectory(
        x=gt.SineSignal(amplitude=-4.2e-4 * scale, bias=-6.8e-4, frequency=4.0, phase=math.pi / 2),
        y=gt.SineSignal(amplitude=0.5e-3 * scale, bias=-1.2e-3, frequency=4.0, phase=0.0),
    ).about(home)
    rr = gt.joint_trajectory(fb.PAPER_LEG, tr)
    return 0.5 * float(np.ptp(rr["omega2"]))


@CLAIMS.add("quadruped.fig8d.omega2", inputs=("Table 3", GEOMETRY), assumptions=(LEG, HOME))
def fig8d_omega2(ctx: Context) -> Claim:
    # Fig. 8 joint speeds along Table 3 about home, and the scale of its amplitudes that would give Fig. 8d's 0.4524 rad/s
    r_home, home = _table3_home(ctx), _home(ctx)
    w2_amp = 0.5 * float(np.ptp(r_home["omega2"]))
    lo, hi = 1.0, 60.0
    for _ in range(18 if ctx.quick else 30):
        mid = 0.5 * (lo + hi)
        try:
            ok = _omega2_amplitude(mid, home) < 0.4524
        except Exception:
            ok = False
        lo, hi = (mid, hi) if ok else (lo, mid)
    scale = 0.5 * (lo + hi)
    return compare_number(
        "quadruped.fig8d.omega2",
        paper=PAPER,
        where="Fig. 8d, section 4.2.1",
        claim="maximum amplitude of the joint speed omega_2 along the Table 3 foot trajectory",
        paper_value=0.4524,
        our_value=w2_amp,
        unit="rad/s",
        rel=0.1,
        why_tolerance="read from the paper's text (4 digits); 10 % covers differences in the leg geometry the paper does not give",
        if_differs=(
            f"with Table 3's sub-millimetre amplitudes about our home point the joints move by "
            f"{0.5 * np.ptp(r_home.states[:, 1]) / DEG:.3f} deg and omega_2 peaks at {w2_amp:.4f} rad/s; Fig. 8d's "
            f"0.4524 rad/s needs the amplitudes scaled by {scale:.1f} (with the same biases) -- not a power of ten, "
            "so not a plain mm/m slip: the foot signals behind Fig. 8 are not those of Table 3 (or the mechanism differs)"
        ),
        details={
            "scale_for_fig8d": scale,
            "q_amplitude_deg": (0.5 * np.degrees(np.ptp(r_home.states, axis=0))).tolist(),
        },
    )


@CLAIMS.add("quadruped.fig8d.omega2_rpm", inputs=("section 4.2.1 omega_2 in rad/s and rpm",))
def fig8d_omega2_rpm(ctx: Context) -> Claim:
    return compare_number(
        "quadruped.fig8d.omega2_rpm",
        paper=PAPER,
        where="section 4.2.1",
        claim="omega_2 = 0.4524 rad/s is 4.32 rpm",
        paper_value=4.32,
        our_value=0.4524 * 60 / (2 * math.pi),
        unit="rpm",
        rel=0.001,
        why_tolerance="unit conversion; the paper gives 3 digits",
    )


@CLAIMS.add("quadruped.fig9.static_below_peak", inputs=("section 3.1 W_leg", GEOMETRY), assumptions=(LEG, WALK_DEMO))
def fig9_static_below_peak(ctx: Context) -> Claim:
    # static torques along the walking demo (stance carries W_leg)
    geom = fb.PAPER_LEG
    _, tau_walk = _walk(ctx)
    tau_home = fb.joint_torques(geom, fb.inverse_kinematics(geom, _home(ctx)), [0.0, -W_LEG])
    return compare_range(
        "quadruped.fig9.static_below_peak",
        paper=PAPER,
        where="Fig. 9b, section 4.2.2",
        claim="the design torque T_Q2 = 16.02 N m (multibody peak) covers the static torque of one leg carrying W_leg = 47.175 N",
        paper_value=16.02,
        our_value=float(np.max(np.abs(tau_walk[:, 1]))),
        unit="N m",
        low=0.0,
        high=16.02,
        why_tolerance="a dynamic peak must exceed the static stance torque of the same leg",
        note=(
            f"static tau = J^T F with F = (0, -W_leg): at home ({tau_home[0]:.2f}, {tau_home[1]:.2f}) N m; over the walk-demo "
            f"stance up to ({np.max(np.abs(tau_walk[:, 0])):.2f}, {np.max(np.abs(tau_walk[:, 1])):.2f}) N m. Q2 carries the larger "
            "static torque with the foot on coupler 1 -- the reason we put it there (the paper sizes the gearbox on Q2)"
        ),
        if_differs="the static stance torque alone exceeds the published dynamic peak",
    )


def _ik_row(geom: fb.LegGeometry, p: Any) -> list[Any]:
    pr = fb.paper_printed_ik(p[0], p[1], geom, variant="printed")
    ok = bool(fb.reachable(geom, np.asarray(p)))
    if ok:
        q = fb.inverse_kinematics(geom, np.asarray(p))
        qd: Any = [round(float(v), 2) for v in np.degrees(q)]
        Qd: Any = [round(float(v), 2) for v in np.degrees(fb.to_paper_angles(q))]
        Ed: Any = [round(float(v), 4) for v in fb.leg_pose(geom, q).E]
    else:
        qd = Qd = Ed = "unreachable"
    return [
        [round(float(v), 5) for v in p],
        [round(float(v), 4) for v in np.asarray(pr["E"])],
        [round(float(v), 3) for v in np.asarray(pr["Q"])],
        ok,
        Ed,
        qd,
        Qd,
    ]


@CLAIMS.material
def leg_material(ctx: Context) -> None:
    """The printed-equations table and the leg's figures (mechanism, workspace, Fig. 8)."""
    geom, home, ws = fb.PAPER_LEG, _home(ctx), _workspace(ctx)
    t3pts = gt.TABLE3.position(gt.TABLE3.times())
    r_walk, _ = _walk(ctx)
    walk = gt.TRAJECTORY_PRESETS["walk-demo"]
    ctx.add_table(
        "printed eqs. 1-6 vs our derivation",
        [
            "foot target (x, y) [m]",
            "printed E (eqs. 1-2) [m]",
            "printed Q (rad, Q2 with '+180')",
            "ours: reachable",
            "ours E [m]",
            "ours q [deg]",
            "ours Q = -q [deg]",
        ],
        [_ik_row(geom, p) for p in ([-6.8e-4, -1.2e-3], home.tolist(), (home + [0.04, 0.03]).tolist(), [0.2, -0.3])],
    )
    ctx.add_figure(
        plot_mechanism(geom),
        "quadruped_mechanism",
        "Derived 5R leg (paper preset): A1 = (-L_B/2, 0), A2 = (L_B/2, 0), cranks L1, couplers L2 meeting at E, foot P on coupler 1 "
        "produced by L3; q_i from +x counter-clockwise; the paper's Q_i = -q_i.",
    )
    ctx.add_figure(
        plot_workspace(
            ws,
            targets={
                "home stance point": home,
                "Table 3 about O": t3pts,
                "walk-demo path": walk.position(np.linspace(0, 1.571, 60)),
            },
        ),
        "quadruped_workspace",
        "Foot workspace with its serial (boundary) and parallel (couplers aligned) singular curves; "
        "Table 3's targets about O lie outside.",
    )
    ctx.add_figure(
        plot_joint_trajectory(r_walk, title="walk-demo (80 mm stride about home, 4 rad/s)"),
        "quadruped_fig8_walk",
        "Joint angles and speeds along our walk-demo trajectory (cf. Fig. 8).",
    )
    ctx.add_figure(
        plot_joint_trajectory(_table3_home(ctx), title="Table 3 signals about the home point"),
        "quadruped_fig8_table3",
        "Joint angles and speeds along Table 3's signals about our home point: sub-degree motion.",
    )


# -----------------------------------------------------------------------------
# the seabed (section 3, eq. 7, Table 2)
# -----------------------------------------------------------------------------
@CLAIMS.add("quadruped.eq7.f_limit", inputs=("eq. 7", "section 3 soil and foot values"))
def eq7_f_limit(ctx: Context) -> Claim:
    return compare_number(
        "quadruped.eq7.f_limit",
        paper=PAPER,
        where="eq. 7, section 3",
        claim="F_limit = A_tip P_c",
        paper_value=26.2,
        our_value=so.FIRM_MUD.bearing_limit(),
        unit="N",
        rel=0.005,
        why_tolerance="the paper rounds to 3 digits",
    )


@CLAIMS.add("quadruped.eq7.load_exceeds_limit", inputs=("eq. 7", "section 3.1 W_leg, F_e"))
def eq7_load_exceeds_limit(ctx: Context) -> Claim:
    flim = so.FIRM_MUD.bearing_limit()
    return compare_exact(
        "quadruped.eq7.load_exceeds_limit",
        paper=PAPER,
        where="section 3.1",
        claim="one leg's load F(t) = W_leg + F_e sin exceeds F_limit, so the soil deforms",
        paper_value=True,
        our_value=bool(W_LEG - 1.0 > flim),
        note=f"W_leg - F_e = {W_LEG - 1:.2f} N > {flim:.2f} N at every instant "
        f"({(W_LEG - 1) / flim:.2f} x); check_bearing warns (PhysicalLimitWarning)",
    )


@CLAIMS.add("quadruped.sec3.tip_area", inputs=("section 3 foot radius R = 31 mm",), assumptions=(TIP,))
def sec3_tip_area(ctx: Context) -> Claim:
    return compare_number(
        "quadruped.sec3.tip_area",
        paper=PAPER,
        where="section 3",
        claim="A_tip = 7.6e-4 m^2 'from its geometry'",
        paper_value=7.6e-4,
        our_value=math.pi * (so.TIP_RADIUS / 2) ** 2,
        unit="m^2",
        rel=0.01,
        why_tolerance="the paper gives 2 digits",
        note="our reading: the circle of radius R/2 = 15.5 mm (the plane depth R/2 of section 3.2), pi (R/2)^2",
    )


@CLAIMS.add("quadruped.sec31.volume", inputs=("section 3.1 V_P",))
def sec31_volume(ctx: Context) -> Claim:
    return compare_number(
        "quadruped.sec31.volume",
        paper=PAPER,
        where="section 3.1",
        claim="V_P = 2R x 2R x R for R = 0.031 m",
        paper_value=1.2e-4,
        our_value=pen.penetration_volume(),
        unit="m^3",
        rel=0.01,
        why_tolerance="the paper gives 2 digits (0.00012)",
    )


@CLAIMS.add("quadruped.sec31.mud_mass", inputs=("section 3.1 mud density, V_P",))
def sec31_mud_mass(ctx: Context) -> Claim:
    m_mud = pen.soil_mass(1580.0)
    return compare_number(
        "quadruped.sec31.mud_mass",
        paper=PAPER,
        where="section 3.1",
        claim="firm-mud mass m = rho V_P",
        paper_value=0.1896,
        our_value=m_mud,
        unit="kg",
        rel=0.01,
        why_tolerance="the paper multiplies the rounded V_P = 0.00012 m^3 (1580 x 0.00012 = 0.1896); the exact 4R^3 is 0.7 % smaller",
        note=f"1580 kg/m^3 x 4 (0.031 m)^3 = {m_mud:.5f} kg; with V_P rounded to 1.2e-4 m^3: 0.1896 kg",
    )


@CLAIMS.add("quadruped.sec32.stiffness", inputs=("section 3.2 stiffness", TABLE2))
def sec32_stiffness(ctx: Context) -> Claim:
    return compare_number(
        "quadruped.sec32.stiffness",
        paper=PAPER,
        where="section 3.2",
        claim="k = (k/l) R = 20 N/m^2 x 0.031 m",
        paper_value=0.62,
        our_value=20.0 * 0.031,
        unit="N/m",
        rel=1e-6,
        why_tolerance="arithmetic",
    )


@CLAIMS.add("quadruped.sec32.static_penetration", inputs=("section 3.1 W_leg", TABLE2, "section 3.2 P_D"))
def sec32_static_penetration(ctx: Context) -> Claim:
    x_static = so.static_penetration(W_LEG, so.FIRM_MUD)
    return inconsistent(
        "quadruped.sec32.static_penetration",
        paper=PAPER,
        where="sections 3.1-3.2, Table 2",
        claim="k = 0.62 N/m is the seabed's contact stiffness under one leg",
        paper_value=0.62,
        our_value=_f(x_static),
        unit="m",
        explanation=(
            f"one leg's weight W_leg = 47.175 N on k = 0.62 N/m settles at W/k = {x_static:.1f} m, against the "
            "soil plane's depth R/2 = 0.0155 m and P_D = 9.78e-8 m; the arithmetic 20 x 0.031 holds, so the unit of "
            "(k/l) from the chain-seabed literature is off: with 20 kN/m^2, k = 620 N/m and W/k = 76 mm. The penetration "
            "model still gives Table 1's velocities because the damping c dominates (c/k = 1.9e7 s)"
        ),
        details={"W_over_k_m": x_static, "k_if_kN": 620.0, "W_over_k_if_kN_m": W_LEG / 620.0},
    )


@CLAIMS.add("quadruped.sec32.damping_load", inputs=("section 3.1 W_leg", "section 3.2 damping regression"))
def sec32_damping_load(ctx: Context) -> Claim:
    clay = so.SOIL_PRESETS["soft-clay"]
    return inconsistent(
        "quadruped.sec32.damping_load",
        paper=PAPER,
        where="section 3.2, Table 2",
        claim="C = 1.166e7 N s/m, regressed 'for a leg weight W_leg = 0.047175 N'",
        paper_value=1.166e7,
        our_value=_f(clay.damping),
        unit="N s/m",
        explanation=(
            "section 3.1 gives W_leg = 47.175 N: 0.047175 is the load in kN (the regression's data are 150-600 kN "
            "loads), so the text's 'N' is a kN/N slip, and the value extrapolates a regression on 150-600 kN "
            "footings down to 0.047 kN. For the 31 mm tip on a soft seabed the half-space radiation damping "
            "(Lysmer's analog, our soft-clay literature preset) is ~1e2 N s/m, five orders of magnitude lower"
        ),
        details={"lysmer_soft_clay_n_s_m": clay.damping},
    )


@CLAIMS.material
def soil_table(ctx: Context) -> None:
    """The soil presets side by side."""
    ctx.add_table(
        "seabed soil presets (firm-mud from the paper; the others are literature presets, see soil.py)",
        [
            "soil",
            "k [N/m]",
            "c [N s/m]",
            "mu_s",
            "mu_k",
            "rho [kg/m^3]",
            "bearing [Pa]",
            "F_limit (A_tip) [N]",
            "W_leg/k [m]",
        ],
        [
            [
                n,
                _f(s.stiffness),
                _f(s.damping),
                _f(s.mu_static, 3),
                _f(s.mu_kinetic, 3),
                s.density,
                _f(s.bearing_pressure),
                _f(s.bearing_limit()),
                _f(so.static_penetration(W_LEG, s)),
            ]
            for n, s in so.SOIL_PRESETS.items()
        ],
    )


# -----------------------------------------------------------------------------
# penetration (Table 1, eq. 8, Fig. 4)
# -----------------------------------------------------------------------------
@CLAIMS.add("quadruped.table1.v_range", inputs=("Table 1", "Fig. 4 Simulink model", TABLE2))
def table1_v_range(ctx: Context) -> Claim:
    _, m1 = _penetration(ctx)
    m_nf = pen.table1_metrics(
        pen.simulate_penetration(pen.PAPER_PENETRATION.replace(friction="none"), duration=1.0, dt=1e-3)
    )
    return compare_number(
        "quadruped.table1.v_range",
        paper=PAPER,
        where="Table 1, Fig. 4",
        claim="Vmax - Vmin of the penetration velocity in firm mud",
        paper_value=6.52e-8,
        our_value=m1.v_range,
        unit="m/s",
        rel=0.005,
        why_tolerance="the paper gives 3 digits",
        note=(
            f"with Fig. 4's friction term mu_d F(t) the net drive is (1 - 0.62) F(t), and the damping dominates: "
            f"udot ~ 0.38 F(t)/c, whose 1 N ripple spans 2 x 0.38/1.166e7 = 6.52e-8 m/s; the steady 47.175 N adds a drift of "
            f"{m1.mean_velocity:.3g} m/s. Without the friction term Vmax - Vmin would be {m_nf.v_range:.3g} m/s"
        ),
    )


@CLAIMS.add("quadruped.table1.t_between", inputs=("Table 1",), assumptions=(LOAD_FREQUENCY,))
def table1_t_between(ctx: Context) -> Claim:
    _, m1 = _penetration(ctx)
    return compare_number(
        "quadruped.table1.t_between",
        paper=PAPER,
        where="Table 1",
        claim="tmax - tmin of the velocity",
        paper_value=1.5,
        our_value=m1.t_between,
        unit="s",
        rel=0.05,
        why_tolerance="read from a plot",
        if_differs=(
            f"the velocity follows F(t), so its maximum and minimum are half a period apart: pi/omega = {m1.t_between:.3f} s "
            "at the 4 rad/s of section 3.2 (the paper gives no frequency for this load); 1.5 s would need omega = "
            f"{math.pi / 1.5:.2f} rad/s"
        ),
    )


@CLAIMS.add("quadruped.table1.depth_paper_method", inputs=("Table 1", "section 3.1"))
def table1_depth_paper_method(ctx: Context) -> Claim:
    _, m1 = _penetration(ctx)
    return compare_number(
        "quadruped.table1.depth_paper_method",
        paper=PAPER,
        where="Table 1, section 3.1",
        claim="maximum penetration depth P_D in firm mud, computed as the paper did: (Vmax - Vmin) x (tmax - tmin)",
        paper_value=9.78e-8,
        our_value=m1.depth_paper_method,
        unit="m",
        rel=0.005,
        why_tolerance="the paper gives 3 digits",
        note="9.78e-8 m is exactly Table 1's 6.52e-8 m/s times its 1.5 s: the product of the two columns, not an integral of the velocity",
    )


@CLAIMS.add("quadruped.table1.depth_integral", inputs=("Table 1", "Fig. 4 Simulink model", TABLE2))
def table1_depth_integral(ctx: Context) -> Claim:
    _, m1 = _penetration(ctx)
    depth15 = float(pen.simulate_penetration(duration=1.5, dt=1e-3)["u"][-1])
    return compare_number(
        "quadruped.table1.depth_integral",
        paper=PAPER,
        where="Table 1, section 3.1",
        claim="P_D = 9.78e-8 m is the depth from integrating the velocity ('with an integrator block')",
        paper_value=9.78e-8,
        our_value=depth15,
        unit="m",
        rel=0.1,
        why_tolerance="a 10 % band for an integrated signal read from a plot",
        if_differs=(
            f"integrating the velocity over 1.5 s gives {depth15:.3g} m ({depth15 / 9.78e-8:.0f} x): the steady leg load "
            f"drives a drift of {m1.mean_velocity:.3g} m/s that the product of Table 1's columns ignores; the oscillating "
            f"part alone spans {m1.depth_oscillation:.3g} m peak to peak; the depth keeps growing towards "
            f"(1 - mu_d) W/k = {0.38 * W_LEG / 0.62:.1f} m with time constant c/k = {1.166e7 / 0.62:.2g} s"
        ),
        details=m1.to_dict(),
    )


@CLAIMS.material
def penetration_figure(ctx: Context) -> None:
    """Fig. 4's model under the paper's load."""
    r_pen, _ = _penetration(ctx)
    ctx.add_figure(
        plot_penetration(r_pen, title="firm mud, F = 47.175 + sin(4t) N, friction as in Fig. 4"),
        "quadruped_table1_penetration",
        "M.S.D.F. penetration (eq. 8, Fig. 4): a velocity ripple of 6.52e-8 m/s on a 1.54e-6 m/s drift; the depth grows linearly.",
    )


# -----------------------------------------------------------------------------
# actuators (section 4.3, Table 5)
# -----------------------------------------------------------------------------
@CLAIMS.add("quadruped.sec43.gearbox_speed", inputs=("section 4.3 motor and joint speeds, ratio 216",))
def sec43_gearbox_speed(ctx: Context) -> Claim:
    return compare_number(
        "quadruped.sec43.gearbox_speed",
        paper=PAPER,
        where="section 4.3",
        claim="omega_gb = 1120 rpm / 6^3",
        paper_value=5.18,
        our_value=_gearbox_output()["speed_rpm"],
        unit="rpm",
        rel=0.002,
        why_tolerance="the paper gives 3 digits",
    )


@CLAIMS.add("quadruped.sec43.gearbox_torque", inputs=("section 4.3 motor torque, ratio 216, T_Q2",))
def sec43_gearbox_torque(ctx: Context) -> Claim:
    lossy = act.gearbox_output(_motor(), act.PAPER_GEARBOX.replace(efficiency_per_stage=0.95))
    return compare_number(
        "quadruped.sec43.gearbox_torque",
        paper=PAPER,
        where="section 4.3",
        claim="T_gb = P / omega_gb with P = 10 W",
        paper_value=18.44,
        our_value=_gearbox_output()["torque"],
        unit="N m",
        rel=0.002,
        why_tolerance="the paper divides by the rounded 5.18 rpm (10 W / 0.54245 rad/s = 18.435 N m); exact 1120/216 rpm gives 18.417",
        note=f"no efficiency (as in the paper); with 95 % per stage the box gives {lossy['torque']:.2f} N m < T_Q2 = 16.02 N m",
    )


@CLAIMS.add("quadruped.sec43.three_stages", inputs=("section 4.3", "Table 5"))
def sec43_three_stages(ctx: Context) -> Claim:
    sizing = act.size_gearbox(act.JointRequirement(16.02, 4.32 * act.RPM), _motor())
    return compare_exact(
        "quadruped.sec43.three_stages",
        paper=PAPER,
        where="section 4.3",
        claim="three 1/6 stages give the torque (16.02 N m) and speed (4.32 rpm) that Q2 needs",
        paper_value=3,
        our_value=sizing.gearbox.stages if sizing.feasible else None,
        note=f"feasible total ratios {sizing.ratio_window[0]:.0f}..{sizing.ratio_window[1]:.0f}; 216 leaves margins "
        f"{sizing.torque_margin:.3f} (torque) and {sizing.speed_margin:.3f} (speed); 36 and 1296 fail",
        if_differs="no stage count of 1/6 meets both",
    )


@CLAIMS.add("quadruped.table5.module", inputs=("Table 5",))
def table5_module(ctx: Context) -> Claim:
    pc = act.check_planetary()
    return compare_exact(
        "quadruped.table5.module",
        paper=PAPER,
        where="Table 5",
        claim="sun (12 teeth, 24 mm) and ring (36 teeth, 72 mm) share one module",
        paper_value=True,
        our_value=bool(pc["module_consistent"]),
        note=f"module {pc['module_sun'] * 1e3:g} mm; coaxial planets have (36 - 12)/2 = {pc['planet_teeth']:g} teeth; 3 planets space "
        "evenly ((12 + 36)/3 = 16)",
    )


@CLAIMS.add("quadruped.table5.stage_ratio", inputs=("Table 5", "section 4.3"))
def table5_stage_ratio(ctx: Context) -> Claim:
    pc = act.check_planetary()
    sol6 = act.planetary_for_ratio(6.0)[0]
    return compare_number(
        "quadruped.table5.stage_ratio",
        paper=PAPER,
        where="Table 5, section 4.3",
        claim="one planetary stage of Table 5 reduces the speed 6:1 (i = 1/6)",
        paper_value=6.0,
        our_value=pc["ratio_ring_fixed"],
        unit="-",
        rel=1e-9,
        why_tolerance="gear ratios are exact tooth-count ratios",
        if_differs=(
            f"with the ring fixed, sun in and carrier out a stage gives 1 + Z_r/Z_s = 1 + 36/12 = {pc['ratio_ring_fixed']:g}; "
            f"the other arrangements give {abs(pc['ratio_carrier_fixed']):g} (carrier fixed) and {pc['ratio_sun_fixed']:.3f} "
            f"(sun fixed). Three such stages give 4^3 = 64, i.e. 17.5 rpm and 5.5 N m. 1/6 needs Z_r = 5 Z_s: e.g. "
            f"sun {sol6['sun']}, planets {sol6['planet']}, ring {sol6['ring']} (ring pitch diameter {sol6['ring'] * 2} mm at module 2)"
        ),
        details={"check": pc, "tooth_counts_for_6": act.planetary_for_ratio(6.0)[:4]},
    )


@CLAIMS.add("quadruped.table5.whole_depth", inputs=("Table 5",))
def table5_whole_depth(ctx: Context) -> Claim:
    pc = act.check_planetary()
    return inconsistent(
        "quadruped.table5.whole_depth",
        paper=PAPER,
        where="Table 5",
        claim="whole depth h = 7.58 mm (ring) and 9.2 mm (sun) for module 2 mm gears",
        paper_value=[7.58, 9.2],
        our_value=_f(pc["standard_whole_depth"] * 1e3),
        unit="mm",
        explanation=(
            "a standard involute tooth of module m has whole depth 2.25 m = 4.5 mm; Table 5's values are "
            f"{pc['whole_depth_ring_over_standard']:.2f} and {pc['whole_depth_sun_over_standard']:.2f} times that -- "
            "more like rim thicknesses than tooth depths (the table does not define h)"
        ),
    )


@CLAIMS.material
def actuator_envelope(ctx: Context) -> None:
    """The walk-demo cycle's torque-speed requirement against the geared motor (note and figure)."""
    r_walk, tau_walk = _walk(ctx)
    out = _gearbox_output()
    w_walk = np.stack([r_walk["omega1"], r_walk["omega2"]])
    env = act.check_envelope(tau_walk[:, 1], r_walk["omega2"], _motor(), act.PAPER_GEARBOX)
    ctx.add_note(
        f"Actuator envelope (walk-demo, quasi-static stance load W_leg): Q2 peaks at {np.max(np.abs(tau_walk[:, 1])):.2f} N m and "
        f"{np.max(np.abs(r_walk['omega2'])):.3f} rad/s; the 216:1 box gives {out['torque']:.2f} N m up to {out['speed']:.3f} rad/s, so "
        f"{100 * env['inside_fraction']:.0f} % of the cycle is inside (worst speed ratio {env['max_speed_ratio']:.2f}). "
        "Issue #6 feeds the multibody torque-speed envelope through the same check (actuator.check_envelope)."
    )
    ctx.add_figure(
        plot_envelope(
            tau_walk.T,
            w_walk,
            out["torque"],
            out["speed"],
            labels=("Q1", "Q2"),
            title="walk-demo stance torques vs the 6^3 gearbox",
        ),
        "quadruped_envelope",
        "Quasi-static joint torque-speed samples of the walk-demo cycle against the geared motor's rated point.",
    )


# -----------------------------------------------------------------------------
# the PWM map (eq. 9, Tables 4 and 6, Fig. 13)
# -----------------------------------------------------------------------------
@CLAIMS.add("quadruped.eq9.value_at_0rpm", inputs=("eq. 9", "Table 4"))
def eq9_value_at_0rpm(ctx: Context) -> Claim:
    return compare_number(
        "quadruped.eq9.value_at_0rpm",
        paper=PAPER,
        where="eq. 9, Table 4",
        claim="eq. 9 maps 0 rpm to the ESC's neutral 1500 us (Table 4)",
        paper_value=1500.0,
        our_value=float(pw.PAPER_PWM_MAP.pwm(0.0)),
        unit="us",
        abs=0.5,
        why_tolerance="half the 1 us resolution of the ESC command",
        if_differs=(
            "P(0) = p10 = 1501 us: the polynomial misses the neutral by 1 us -- harmless in practice, it lies inside the ESC's "
            "dead band, but the fit does not pass through Table 4's zero row"
        ),
    )


@CLAIMS.add("quadruped.eq9.mse", inputs=("eq. 9", "Table 4", "section 4.6 MSE"))
def eq9_mse(ctx: Context) -> Claim:
    tab = act.bluerobotics_table4()
    resid = np.asarray(pw.PAPER_PWM_MAP.pwm(tab.speed)) - tab.pwm_us
    mse_t4 = float(np.mean(resid**2))
    return compare_number(
        "quadruped.eq9.mse",
        paper=PAPER,
        where="section 4.6",
        claim="eq. 9 fits the motor's rpm-PWM data with MSE = 4.91",
        paper_value=4.91,
        our_value=mse_t4,
        unit="us^2",
        rel=0.1,
        why_tolerance="an MSE over a different sample set can differ by some 10 %",
        if_differs=(
            f"on Table 4's three rows eq. 9 is off by {', '.join(f'{r:+.2f}' for r in resid)} us (MSE {mse_t4:.2f} us^2); the "
            "paper's 4.91 refers to its regression data (the manufacturer's full table, ref. 30), which the paper does not "
            "reproduce, so it cannot be checked; the table fit (monotone, with the dead band) passes through every row"
        ),
        details={
            "residuals_us": resid.tolist(),
            "table_pwm_us": tab.pwm_us.tolist(),
            "table_rpm": tab.rpm_signed.tolist(),
        },
    )


@CLAIMS.add("quadruped.eq9.monotone", inputs=("eq. 9",))
def eq9_monotone(ctx: Context) -> Claim:
    poly = pw.PAPER_PWM_MAP
    lo_w, hi_w = poly.speed_range()
    return compare_exact(
        "quadruped.eq9.monotone",
        paper=PAPER,
        where="eq. 9, Fig. 13",
        claim="the polynomial is an invertible (monotone) speed-to-PWM map over the ESC window",
        paper_value=True,
        our_value=poly.is_monotone(),
        note=f"P' > 0 from {lo_w / act.RPM:.0f} rpm (1100 us) to {hi_w / act.RPM:.0f} rpm (1900 us); beyond the window it folds back",
    )


@CLAIMS.add("quadruped.table6.pwm_amplitudes", inputs=("Table 6", "eq. 9", "ESC range 1100-1900 us"))
def table6_pwm_amplitudes(ctx: Context) -> Claim:
    motor = _motor()
    return inconsistent(
        "quadruped.table6.pwm_amplitudes",
        paper=PAPER,
        where="Table 6",
        claim="PWM sine signals of amplitude 4729.752 us (Q1) and 1034.004 us (Q2) about 1500 us",
        paper_value=[4729.752, 1034.004],
        our_value=[motor.pwm_min_us, motor.pwm_max_us],
        unit="us",
        explanation=(
            "the ESC accepts 1100-1900 us (at most 400 us about neutral), and no speed within eq. 9's validity maps "
            "to 6229.752 or 2534.004 us. Divided by the 6^3 gear factor the amplitudes are 21.897 deg and 4.787 deg: "
            "Table 6 lists 6^3 x the joint-angle amplitude in degrees (the 'angular position multiplied by 6^3' of "
            "section 4.6) plus a 1500 bias, not pulse widths. We use 21.897 deg and 4.787 deg at 0.374 rad/s as the "
            "joint setpoints of Figs. 17-18"
        ),
        details={"amplitude_over_216_deg": [4729.752 / 216, 1034.004 / 216]},
    )


@CLAIMS.material
def pwm_figure(ctx: Context) -> None:
    """Fig. 13: eq. 9 against the table fit."""
    ctx.add_figure(
        plot_pwm_maps(
            {"eq. 9 (paper)": pw.PAPER_PWM_MAP, "table fit": pw.table_pwm_map(extrapolate=True)},
            table=act.bluerobotics_table4(),
            motor=_motor(),
        ),
        "quadruped_fig13_pwm",
        "Speed -> PWM: eq. 9 (no dead band, P(0) = 1501 us) and the monotone fit of Table 4 "
        "with the +-25 us dead band (dashed: linear continuation beyond the table, off by default).",
    )


# -----------------------------------------------------------------------------
# the joint loop (section 5, Figs. 17-18)
# -----------------------------------------------------------------------------
def _mse_claim(ctx: Context, j: str) -> Claim:
    runs, mses = _joint_runs(ctx)
    where, pv = {"q1": ("Fig. 17", 1.743e-7), "q2": ("Fig. 18", 5.4184e-7)}[j]
    ours = mses[j]["rev"]
    claim_id = f"quadruped.fig{17 if j == 'q1' else 18}.mse_{j}"
    return compare_range(
        claim_id,
        paper=PAPER,
        where=f"{where}, section 5",
        claim=f"tracking MSE of {j.upper()} (no unit given)",
        paper_value=pv,
        our_value=ours,
        unit="rev^2 (joint)",
        low=pv / 10,
        high=pv * 10,
        why_tolerance=(
            "order of magnitude: our ESC dead band (25 us), motor lag (0.03 s) and loop period (0.01 s) are assumptions "
            "the paper does not give, and the error scales with the dead band squared"
        ),
        note=(
            f"ours, eq. 9 feedforward + the paper's PID through an ESC with a +-25 us dead band: "
            f"{mses[j]['rad']:.3g} rad^2 = {mses[j]['deg']:.3g} deg^2 = {ours:.3g} rev^2 of the joint "
            f"({mses[j]['motor_rad']:.3g} rad^2 at the motor); only joint rev^2 lands on the paper's order of magnitude, "
            f"so that is the most likely unit. The error comes from the dead band at the speed reversals: without it "
            f"{jt.tracking_mse(runs[j + '_nodb'], unit='rev'):.2g} rev^2; with the table map's dead-band-aware feedforward "
            f"{jt.tracking_mse(runs[j + '_table'], unit='rev'):.2g} rev^2"
        ),
        if_differs=(
            f"ours {ours:.3g} rev^2 ({mses[j]['rad']:.3g} rad^2) is outside a factor 10 of the paper's value in every "
            "unit we tried"
        ),
        basis="calibrated",
        calibrated=[CAL_MSE[j]],
        sensitivity=[
            sensitivity(
                "the MSE's unit (the paper gives none)",
                f"read in {u}",
                agrees=pv / 10 <= v <= pv * 10,
                basis="paper",
                our_value=v,
            )
            for u, v in (
                ("rad^2", mses[j]["rad"]),
                ("deg^2", mses[j]["deg"]),
                ("rad^2 at the motor", mses[j]["motor_rad"]),
            )
        ]
        + [
            sensitivity(
                ESC.name,
                alt,
                agrees=pv / 10 <= v <= pv * 10,
                basis="calibrated",
                our_value=v,
                note="rev^2 of the joint",
            )
            for alt, v in (
                (ESC.alternatives[0], jt.tracking_mse(runs[j + "_nodb"], unit="rev")),
                (ESC.alternatives[1], jt.tracking_mse(runs[j + "_table"], unit="rev")),
            )
        ],
        details={
            "mse": mses[j],
            "mse_table_map_rev2": jt.tracking_mse(runs[j + "_table"], unit="rev"),
            "mse_no_dead_band_rev2": jt.tracking_mse(runs[j + "_nodb"], unit="rev"),
        },
    )


@CLAIMS.add(
    "quadruped.fig17.mse_q1",
    basis="calibrated",
    calibrated=(CAL_MSE["q1"],),
    inputs=("eq. 9", "Table 6 set points", "section 5 PID gains"),
    assumptions=(ESC,),
)
def fig17_mse_q1(ctx: Context) -> Claim:
    return _mse_claim(ctx, "q1")


@CLAIMS.add(
    "quadruped.fig18.mse_q2",
    basis="calibrated",
    calibrated=(CAL_MSE["q2"],),
    inputs=("eq. 9", "Table 6 set points", "section 5 PID gains"),
    assumptions=(ESC,),
)
def fig18_mse_q2(ctx: Context) -> Claim:
    return _mse_claim(ctx, "q2")


@CLAIMS.add(
    "quadruped.sec62.q2_error_larger", inputs=("eq. 9", "Table 6 set points", "section 5 PID gains"), assumptions=(ESC,)
)
def sec62_q2_error_larger(ctx: Context) -> Claim:
    _, mses = _joint_runs(ctx)
    bl = jt.simulate_joint(
        jt.PAPER_DRIVE.replace(backlash=0.5 * DEG),
        jt.TABLE6_SETPOINTS["q2"],
        gains="paper-q2",
        cycles=1.0 if ctx.quick else 2.0,
        command_map=pw.PAPER_PWM_MAP,
    )
    return compare_exact(
        "quadruped.sec62.q2_error_larger",
        paper=PAPER,
        where="section 6.2",
        claim="Q2's tracking error is larger than Q1's (MSE_Q2 > MSE_Q1)",
        paper_value=True,
        our_value=bool(mses["q2"]["rad"] > mses["q1"]["rad"]),
        if_differs=(
            f"in our loop MSE_Q1 = {mses['q1']['rad']:.3g} and MSE_Q2 = {mses['q2']['rad']:.3g} rad^2: the dead band "
            "error at the reversals depends little on the amplitude. The paper suspects gearbox backlash at touch-down; a "
            "motor-side encoder (as on the testbed) cannot see backlash: with 0.5 deg of play the encoder's MSE is "
            f"{jt.tracking_mse(bl, unit='rad'):.3g} rad^2 while the true joint's is {jt.tracking_mse(bl, unit='rad', signal='q'):.3g} rad^2 "
            "-- so Q2's larger error needs another cause in the motor loop (e.g. the touch-down load, not modelled here)"
        ),
    )


@CLAIMS.material
def tracking_figures(ctx: Context) -> None:
    """Figs. 17-18: the setpoints tracked with the eq. 9 and the table feedforward."""
    runs, _ = _joint_runs(ctx)
    ctx.add_figure(
        plot_tracking(
            {"Q1, eq. 9 map": runs["q1"], "Q1, table map": runs["q1_table"]},
            title="Q1: Table 6 setpoint (21.9 deg, 0.374 rad/s)",
        ),
        "quadruped_fig17_q1",
        "PID tracking of Q1 (cf. Fig. 17): the eq. 9 feedforward ignores the ESC dead band, errors at the reversals.",
    )
    ctx.add_figure(
        plot_tracking(
            {"Q2, eq. 9 map": runs["q2"], "Q2, table map": runs["q2_table"]},
            title="Q2: Table 6 setpoint (4.79 deg, 0.374 rad/s)",
        ),
        "quadruped_fig18_q2",
        "PID tracking of Q2 (cf. Fig. 18).",
    )


@CLAIMS.material
def tuning_note(ctx: Context) -> None:
    """The tuning helper on Q1 (skipped with --quick)."""
    if ctx.quick:
        return
    ctx.step("PID tuning demo")
    res = jt.tune_pid(jt.PAPER_DRIVE, jt.TABLE6_SETPOINTS["q1"], initial="paper-q1", cycles=1.0, max_evaluations=120)
    ctx.add_note(
        f"Tuning helper (tune_pid, Nelder-Mead on the tracking MSE, Q1 setpoint, eq. 9 map): MSE {res.initial_mse:.3g} -> "
        f"{res.mse:.3g} rad^2 in {res.evaluations} simulations, gains kp {res.gains.kp * DEG:.3g}, ki {res.gains.ki * DEG:.3g}, "
        f"kd {res.gains.kd * DEG:.3g} us/deg (paper 0.24, 0.265, 0.0029)."
    )
