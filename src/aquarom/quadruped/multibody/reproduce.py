"""Reproduction of the paper's multibody gait results (section 4.1-4.2, Figs. 8-9).

Runs the MuJoCo quadruped on the paper's Table 2 firm mud and on the
literature soft-clay preset, with (a) the paper's Table 3 foot signals (about
the leg's home stance point: about the base origin O, as printed, they are out
of the workspace) and (b) the same signal shape with the stride amplitude that
produces 0.2 m/s by no-slip kinematics. Checks the standing equilibrium
(normal forces vs underwater weight, sink rate vs W / (4 c)), and reports the
walking speed, the peak joint speed omega_2 and torque T_Q2, and the maximum
penetration against the soil plane depth R/2.

Each claim is a small function of :data:`CLAIMS` (``reproduce`` is the registry,
the provider ``aquarom reproduce quadruped`` loads); the runs they share are
computed once per reproduction (``ctx.memo``), and only those a claim needs
(``aquarom reproduce quadruped.mb.omega2`` runs three gaits, not the standing
checks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import refs
from ...claims import Assumption, Claim, ClaimRegistry, Context, compare_number, compare_range
from ...plotting import subplots
from ..gait import TRAJECTORY_PRESETS, implied_speed
from ..soil import SoilParams
from .contact import plane_depth, resolve_soil
from .params import ASSUMPTIONS, LEG_NAMES, RobotParams, StepOptions
from .results import QuadrupedResult
from .setpoints import QuadrupedGait, stride_amplitude_for_speed
from .sim import simulate

__all__ = ["CLAIMS", "reproduce"]

CLAIMS = ClaimRegistry(
    "quadruped.multibody",
    title="Quadruped multibody gait (MuJoCo, closed five-bar legs, soil law)",
    paper=refs.QUADRUPED,
)
#: the provider the reproduction runner loads (``aquarom.quadruped.multibody.reproduce:reproduce``)
reproduce = CLAIMS

PAPER = refs.QUADRUPED.file
PAPER_SPEED = 0.2
PAPER_OMEGA2 = 0.4524
PAPER_TQ2 = 16.02
SOILS = ("firm_mud", "soft_clay")


# -- the shared runs -------------------------------------------------------------------
@dataclass(frozen=True)
class Setup:
    """What every claim shares: the robot, the two gaits, the step, the run length."""

    robot: RobotParams
    options: StepOptions
    table3: QuadrupedGait
    fast: QuadrupedGait
    amp: float
    duration: float
    cycles: int

    @property
    def period(self) -> float:
        return self.table3.period


def _setup(ctx: Context) -> Setup:
    def make() -> Setup:
        cycles = 2 if ctx.quick else 6
        table3 = QuadrupedGait(TRAJECTORY_PRESETS["table3_home"], "walk", "table3_home")
        T = table3.period
        amp = stride_amplitude_for_speed(PAPER_SPEED, table3.trajectory.frequency, 0.5)
        fast = QuadrupedGait(TRAJECTORY_PRESETS["walk_demo"], "walk", "speed_0.2").with_amplitude(amp_x=-amp)
        duration = T + cycles * T + 0.05  # the ramp, then the analysed cycles
        return Setup(RobotParams(), StepOptions(dt=1e-3, log_dt=0.005), table3, fast, amp, duration, cycles)

    return ctx.memo("quadruped.mb:setup", make)


def _soil(name: str) -> SoilParams:
    return resolve_soil(name)


def _run(ctx: Context, soil: str, gait: str) -> QuadrupedResult:
    """The walking run of ``gait`` (``"table3"`` or ``"speed"``) on ``soil``, computed once."""
    s = _setup(ctx)

    def make() -> QuadrupedResult:
        ctx.step(f"quadruped multibody: {gait} gait on {soil}")
        g = s.table3 if gait == "table3" else s.fast
        r = simulate(s.robot, g, soil=_soil(soil), duration=s.duration, solver=s.options)
        r.raise_for_status()
        return r

    res = ctx.memo(f"quadruped.mb:run:{soil}:{gait}", make)
    assert isinstance(res, QuadrupedResult)
    return res


def _standing(ctx: Context) -> dict[str, dict[str, float]]:
    """Standing on each soil: the normal forces against the underwater weight, penetration and creep."""

    def make() -> dict[str, dict[str, float]]:
        ctx.step("quadruped multibody: standing checks")
        s = _setup(ctx)
        still = QuadrupedGait(
            TRAJECTORY_PRESETS["table3_home"].replace(**{"x.amplitude": 0.0, "y.amplitude": 0.0}), "walk", "stand"
        )
        W = s.robot.underwater_weight()
        out: dict[str, dict[str, float]] = {}
        for sname in SOILS:
            soil = _soil(sname)
            res = simulate(
                s.robot,
                still,
                soil=soil,
                duration=1.0 if ctx.quick else 3.0,
                solver=StepOptions(dt=1e-3, log_dt=0.01, settle_time=4.0),
                ramp_time=0.0,
            )
            res.raise_for_status()
            k = res.t >= 4.0
            tn = res["total_normal"][k]
            pen = res.foot_array("penetration")[k]
            rate = float(np.polyfit(res.t[k], pen.mean(axis=1), 1)[0])
            out[sname] = {
                "sum_normal_n": float(tn.mean()),
                "underwater_weight_n": W,
                "residual": float(abs(tn.mean() - W) / W),
                "penetration_m": float(pen.mean()),
                "static_penetration_m": soil.stiffness and (W / 4 / soil.stiffness),
                "sink_rate_m_s": rate,
                "creep_rate_W_over_4c_m_s": W / 4 / soil.damping if soil.damping else math.inf,
            }
        return out

    return ctx.memo("quadruped.mb:standing", make)


def _peak(res: QuadrupedResult, joint: str, kind: str) -> float:
    """Largest |rate| [rad/s] or |torque| [N m] of ``joint`` (``q1``/``q2``) over the four legs, walking window."""
    w = res.walking_window()
    suffix = "_rate" if kind == "rate" else "_torque"
    return float(max(np.max(np.abs(res[f"{L}_{joint}{suffix}"][w])) for L in LEG_NAMES))


#: the multibody model's assumptions (:data:`~aquarom.quadruped.multibody.params.ASSUMPTIONS`)
ROBOT = Assumption(
    "trunk box, mass split, buoyancy, leg placement and link sections where the paper is silent",
    "docs/guides/multibody.md (assumptions); aquarom.quadruped.multibody.params.ASSUMPTIONS",
)
STRIDE = Assumption(
    "stride amplitude A_x = v pi / (2 omega) with the stance over the lower half of the ellipse, 20 mm lift",
    "docs/guides/multibody.md: Gait",
)
_INPUTS = ("Table 3 gait", "Table 2 firm mud", "section 2.1 leg geometry", "section 3.1 W_leg")


# -- the claims --------------------------------------------------------------------------
@CLAIMS.add("quadruped.mb.speed.table3", tags=("quick",), inputs=_INPUTS, assumptions=(ROBOT,))
def speed_table3(ctx: Context) -> Claim:
    s = _setup(ctx)
    t3, t3_sc = _run(ctx, "firm_mud", "table3"), _run(ctx, "soft_clay", "table3")
    v_implied = implied_speed(TRAJECTORY_PRESETS["table3_home"])
    v3 = t3.walking_speed()
    summary = t3.summary()
    return compare_number(
        "quadruped.mb.speed.table3",
        paper=PAPER,
        where="Sec. 4.1",
        claim="the gait with Table 3's signals walks at V = 0.2 m/s (measured on the 6-DOF joint)",
        paper_value=PAPER_SPEED,
        our_value=v3,
        unit="m/s",
        rel=0.25,
        why_tolerance="a walking speed read from a simulation of a differently detailed model; 25% covers slip and trunk details",
        if_differs=(
            f"Table 3's x amplitude is 0.42 mm: the foot sweeps 2 x 0.42 = 0.84 mm per cycle of 2 pi / 4 = {s.period:.3f} s, so "
            f"a non-slipping stance foot can move the body at most {v_implied * 1e3:.2f} mm/s, 375x less than 0.2 m/s. "
            f"The multibody run on the paper's firm mud gives {v3 * 1e3:.2f} mm/s: the 0.5 mm lift is smaller than the "
            f"trunk's own sway, so all four feet stay on the soil (duty factor {summary['duty_factor']:.2f}) and "
            f"drag, slipping {100 * (1 - summary['stick_fraction']):.0f}% of the time; on soft clay "
            f"{t3_sc.walking_speed() * 1e3:.2f} mm/s. The paper's 0.2 m/s is not produced by its own signal parameters."
        ),
        details={"implied_speed_m_s": v_implied, "soft_clay_m_s": t3_sc.walking_speed(), "cycles": s.cycles},
    )


@CLAIMS.add(
    "quadruped.mb.speed.stride_for_0.2",
    tags=("quick",),
    inputs=_INPUTS + ("section 4.1 0.2 m/s",),
    assumptions=(ROBOT, STRIDE),
)
def speed_stride(ctx: Context) -> Claim:
    s = _setup(ctx)
    sp_fm, sp_sc = _run(ctx, "firm_mud", "speed"), _run(ctx, "soft_clay", "speed")
    vfm, vsc = sp_fm.walking_speed(), sp_sc.walking_speed()
    summary = sp_fm.summary()
    return compare_number(
        "quadruped.mb.speed.stride_for_0.2",
        paper=PAPER,
        where="Sec. 4.1",
        claim="a gait of Table 3's form at 4 rad/s walks at 0.2 m/s (our stride amplitude solved for it, paper soil)",
        paper_value=PAPER_SPEED,
        our_value=vfm,
        unit="m/s",
        rel=0.25,
        why_tolerance="the no-slip kinematic relation that set the amplitude neglects slip and the duty factor's variation: 25%",
        if_differs=(
            f"With the stride amplitude A_x = {s.amp * 1e3:.1f} mm (A = v pi / (2 omega), stance over the lower half of "
            f"the ellipse) and a 20 mm lift, the multibody robot reaches {vfm:.3f} m/s on the paper's firm mud and "
            f"{vsc:.3f} m/s on soft clay. On the paper's soil (k = 0.62 N/m, c = 1.166e7 N s/m) the feet cannot press "
            "in: the soil acts as a rigid, perfectly plastic floor, the four position-servoed legs over-constrain the "
            "trunk and the stance feet slip (stick fraction "
            f"{summary['stick_fraction']:.2f}); on soft clay the feet slip on mu_k = 0.26. "
            "Kinematics alone does not give the paper's 0.2 m/s."
        ),
        details={"amp_x_m": s.amp, "soft_clay_m_s": vsc, "duty_factor_firm_mud": summary["duty_factor"]},
    )


@CLAIMS.add("quadruped.mb.omega2", tags=("quick",), inputs=_INPUTS, assumptions=(ROBOT,))
def omega2(ctx: Context) -> Claim:
    t3 = _run(ctx, "firm_mud", "table3")
    sp_fm, sp_sc = _run(ctx, "firm_mud", "speed"), _run(ctx, "soft_clay", "speed")
    w3 = _peak(t3, "q2", "rate")
    wfm, wsc = _peak(sp_fm, "q2", "rate"), _peak(sp_sc, "q2", "rate")
    return compare_number(
        "quadruped.mb.omega2",
        paper=PAPER,
        where="Fig. 8d, Sec. 4.2.1",
        claim="peak angular speed of active joint Q2 over the gait: omega_2 = 0.4524 rad/s (4.32 rpm)",
        paper_value=PAPER_OMEGA2,
        our_value=w3,
        unit="rad/s",
        rel=0.2,
        why_tolerance="a peak read off a figure of a different joint layout: 20%",
        if_differs=(
            f"With Table 3's sub-millimetre foot amplitudes the Q2 joints of our model move by milliradians: peak "
            f"{w3:.4f} rad/s on firm mud. The 0.4524 rad/s of Fig. 8d implies foot motions of centimetres. With the "
            f"stride that kinematically produces 0.2 m/s the peak Q2 speed is {wfm:.3f} rad/s (firm mud) and "
            f"{wsc:.3f} rad/s (soft clay), the same order as the paper's value; the paper's figure does not follow "
            "from its Table 3."
        ),
        details={"speed_gait_firm_mud": wfm, "speed_gait_soft_clay": wsc, "peak_q1_table3": _peak(t3, "q1", "rate")},
    )


@CLAIMS.add("quadruped.mb.torque_q2", tags=("quick",), inputs=_INPUTS, assumptions=(ROBOT,))
def torque_q2(ctx: Context) -> Claim:
    s = _setup(ctx)
    t3 = _run(ctx, "firm_mud", "table3")
    sp_fm, sp_sc = _run(ctx, "firm_mud", "speed"), _run(ctx, "soft_clay", "speed")
    W = s.robot.underwater_weight()
    tq3 = _peak(t3, "q2", "torque")
    tfm, tsc = _peak(sp_fm, "q2", "torque"), _peak(sp_sc, "q2", "torque")
    return compare_number(
        "quadruped.mb.torque_q2",
        paper=PAPER,
        where="Fig. 9b, Sec. 4.2.2",
        claim="design torque of active joint Q2 (maximum amplitude over the gait): T_Q2 = 16.02 N m",
        paper_value=PAPER_TQ2,
        our_value=tq3,
        unit="N m",
        rel=0.2,
        why_tolerance="masses and the trunk layout are our assumptions (Fig. 1b is not in the text): 20%",
        if_differs=(
            f"With Table 3's gait the robot barely moves and Q2 carries the static load: peak {tq3:.2f} N m on firm mud "
            f"(underwater weight {W:.1f} N, our assumed trunk density; the paper's 47.175 N per leg would scale it by "
            f"{4 * 47.175 / W:.2f}). With the 0.2 m/s stride the peak Q2 torque is {tfm:.1f} N m (firm mud) and "
            f"{tsc:.1f} N m (soft clay): the gait that actually walks needs several times the paper's design torque."
        ),
        details={"speed_gait_firm_mud": tfm, "speed_gait_soft_clay": tsc, "peak_q1_table3": _peak(t3, "q1", "torque")},
    )


@CLAIMS.add(
    "quadruped.mb.max_penetration",
    tags=("quick",),
    inputs=_INPUTS + ("section 3.2 maximum penetration",),
    assumptions=(ROBOT,),
)
def max_penetration(ctx: Context) -> Claim:
    s = _setup(ctx)
    depth = plane_depth(s.robot.leg.foot_radius)
    t3, sp_fm = _run(ctx, "firm_mud", "table3"), _run(ctx, "firm_mud", "speed")
    t3_sc, sp_sc = _run(ctx, "soft_clay", "table3"), _run(ctx, "soft_clay", "speed")
    stand = _standing(ctx)
    fm = stand["firm_mud"]
    pen3 = max(t3.max_penetration(), sp_fm.max_penetration())
    return compare_range(
        "quadruped.mb.max_penetration",
        paper=PAPER,
        where="Sec. 3.2",
        claim="the feet stay within the soil reference plane: penetration < plane depth R/2 = 0.0155 m (firm mud)",
        paper_value=depth,
        our_value=pen3,
        unit="m",
        low=0.0,
        high=depth,
        why_tolerance="the claim is an inequality",
        note=(
            f"Holds over the simulated gaits ({pen3:.2e} m), but only because the damper c = 1.166e7 N s/m lets the feet "
            f"creep at W/(4c) = {fm['creep_rate_W_over_4c_m_s']:.2e} m/s (measured "
            f"{fm['sink_rate_m_s']:.2e} m/s standing): the static penetration under the paper's "
            f"k = 0.62 N/m is W/(4k) = {fm['static_penetration_m']:.1f} m; a standing robot would "
            f"reach R/2 after about {depth / max(fm['creep_rate_W_over_4c_m_s'], 1e-30) / 3600:.1f} h."
        ),
        details={"soft_clay_m": max(t3_sc.max_penetration(), sp_sc.max_penetration()), "standing": stand},
    )


# -- figures, tables, notes ----------------------------------------------------------------
def _fig_joints(runs: dict[str, QuadrupedResult], title: str) -> Any:
    fig, axes = subplots(3, 2, figsize=(10, 8), sharex="col")
    for col, (label, res) in enumerate(runs.items()):
        w = res.walking_window()
        t = res.t[w] - res.t[w][0]
        for j, (name, unit, suffix) in enumerate(
            (("angle", "rad", ""), ("speed", "rad/s", "_rate"), ("torque", "N m", "_torque"))
        ):
            ax = axes[j, col]
            for q, ls in (("q1", "-"), ("q2", "--")):
                ax.plot(t, res[f"LF_{q}{suffix}"][w], ls, label=f"LF {q}")
            ax.set_ylabel(f"{name} [{unit}]")
            if j == 0:
                ax.set_title(label, fontsize=9)
            ax.legend(fontsize=7)
        axes[2, col].set_xlabel("time in the analysed cycles [s]")
    fig.suptitle(title)
    return fig


@CLAIMS.material
def figures(ctx: Context) -> None:
    """The joints of the front-left leg (cf. Figs. 8-9), the torque-speed envelope and its requirements file."""
    t3, sp_sc = _run(ctx, "firm_mud", "table3"), _run(ctx, "soft_clay", "speed")
    fig = _fig_joints(
        {"Table 3 gait, firm mud": t3, "0.2 m/s stride, soft clay": sp_sc},
        "front-left leg: Q1, Q2 angle, speed, torque (cf. Figs. 8-9)",
    )
    ctx.add_figure(
        fig,
        "quadruped_mb_joints",
        "Front-left leg active joints over the analysed cycles: angle, speed and "
        "torque (cf. the paper's Figs. 8 and 9).",
    )
    env = sp_sc.envelope()
    ctx.add_figure(
        env.figure("torque-speed requirement, 0.2 m/s stride on soft clay"),
        "quadruped_mb_envelope",
        "Torque-speed requirement envelope of the eight active joints (peak box, RMS dots).",
    )
    env.to_json(ctx.out / "quadruped_mb_requirements.json")


@CLAIMS.material
def tables(ctx: Context) -> None:
    """The runs, the standing checks, and (full runs) the step-size convergence."""
    rows = []
    for sname in SOILS:
        for gname in ("table3", "speed"):
            res = _run(ctx, sname, gname)
            s = res.summary()
            rows.append(
                [
                    sname,
                    gname,
                    s["walking_speed_m_s"],
                    _peak(res, "q1", "rate"),
                    _peak(res, "q2", "rate"),
                    _peak(res, "q1", "torque"),
                    _peak(res, "q2", "torque"),
                    s["max_penetration_m"],
                    s["max_closure_error_m"],
                    s["stick_fraction"],
                    s["duty_factor"],
                ]
            )
    ctx.add_table(
        "multibody runs (dt = 1 ms, implicit soil and servo forces)",
        [
            "soil",
            "gait",
            "speed m/s",
            "peak w1 rad/s",
            "peak w2 rad/s",
            "peak T1 N m",
            "peak T2 N m",
            "max penetration m",
            "max closure error m",
            "stick fraction",
            "duty factor",
        ],
        rows,
    )
    stand = _standing(ctx)
    ctx.add_table(
        "standing on the soil: normal forces vs underwater weight, penetration, creep",
        [
            "soil",
            "sum of normal forces N",
            "underwater weight N",
            "rel. residual",
            "penetration m",
            "W/(4k) m",
            "sink rate m/s",
            "W/(4c) m/s",
        ],
        [
            [
                k,
                v["sum_normal_n"],
                v["underwater_weight_n"],
                v["residual"],
                v["penetration_m"],
                v["static_penetration_m"],
                v["sink_rate_m_s"],
                v["creep_rate_W_over_4c_m_s"],
            ]
            for k, v in stand.items()
        ],
    )
    if ctx.quick:
        return
    ctx.step("quadruped multibody: step-size convergence")
    s = _setup(ctx)
    conv: list[list[Any]] = []
    for dt in (5e-4, 1e-3, 2e-3):
        r = simulate(
            s.robot,
            s.fast,
            soil=_soil("firm_mud"),
            duration=s.duration,
            solver=StepOptions(dt=dt, log_dt=max(dt, 0.005)),
        )
        if not r.ok:
            conv.append([dt, r.message, None, None, None])
            continue
        conv.append([dt, r.walking_speed(), _peak(r, "q2", "rate"), _peak(r, "q2", "torque"), r.max_closure_error()])
    ctx.add_table(
        "step-size convergence: 0.2 m/s stride on firm mud",
        ["dt s", "speed m/s", "peak w2 rad/s", "peak T2 N m", "max closure error m"],
        conv,
    )


@CLAIMS.material
def notes(ctx: Context) -> None:
    """The model, its assumptions, the stride amplitude."""
    s = _setup(ctx)
    ctx.add_note(
        "MuJoCo multibody: trunk box, four closed five-bar legs (the seabed-legs model's geometry, connect equalities at "
        "the distal joint E), sphere feet R = 0.031 m; the soil law is aquarom's (not MuJoCo's contact), applied at each "
        "foot and integrated implicitly together with the PD servos (kp = 2000 N m/rad, kd = 20 N m s/rad)."
    )
    for a in ASSUMPTIONS:
        ctx.add_note(a)
    ctx.add_note(
        f"Stride amplitude for 0.2 m/s at 4 rad/s: A_x = v pi / (2 omega) = {s.amp * 1e3:.1f} mm (no slip, stance over the "
        "lower half of the ellipse); the 20 mm lift is the seabed-legs model's walk_demo trajectory."
    )
