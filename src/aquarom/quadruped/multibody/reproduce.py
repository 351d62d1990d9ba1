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

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ... import refs
from ...claims import Assumption, Claim, ClaimRegistry, Context, compare_number, compare_range
from ...errors import PhysicalLimitWarning
from ...plotting import subplots
from ..actuator import MOTOR_PRESETS, PAPER_GEARBOX, gearbox_output
from ..gait import TRAJECTORY_PRESETS, implied_speed
from ..soil import SoilParams
from ._mujoco import mujoco_module
from .contact import plane_depth, resolve_soil
from .hydro import HYDRO_TERMS, HydroParams
from .mjcf import build_mjcf, build_model
from .params import ASSUMPTIONS, LEG_NAMES, RobotParams, ServoParams, StepOptions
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


#: the walking speeds of the hydrodynamics claim [m/s] (stride amplitudes by no-slip kinematics, walk_demo form)
HYDRO_SPEEDS = (0.05, 0.1, 0.2)
#: the hydrodynamic configurations walked at each speed: off, each term alone, all, and the control (drag with
#: every C_d x 1e-3: a perturbation with no physical weight, which measures the stick-slip walk's own sensitivity)
HYDRO_CASES = ("off", *HYDRO_TERMS, "all", "control")


def _hydro_params(case: str) -> HydroParams:
    if case == "control":
        return HydroParams(drag=True, cd_link=1.2e-3, cd_foot=0.47e-3, cd_trunk=1.05e-3)
    return HydroParams.parse(case.replace("_", "-"))


def _torques(res: QuadrupedResult) -> tuple[float, float]:
    """Peak and largest per-joint RMS of the eight servo torques [N m] over the walking window."""
    w = res.walking_window()
    tq = np.array([res[f"{L}_{q}_torque"][w] for L in LEG_NAMES for q in ("q1", "q2")])
    return float(np.max(np.abs(tq))), float(np.max(np.sqrt(np.mean(tq * tq, axis=1))))


def _drag_loads(robot: RobotParams, stance: Any, speed: float, joint_speed: float) -> dict[str, float]:
    """What the drag term itself applies, from the model (no walk): the force on the robot moving at ``speed``
    [m/s] (surge) and the largest active-joint torque when one joint turns at ``joint_speed`` [rad/s]."""
    mujoco = mujoco_module()
    h = build_model(dataclasses.replace(robot, hydro=HydroParams(drag=True)), ServoParams(), StepOptions(), stance)
    m = h.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    rest = d.qfrc_passive.copy()  # the buoyancy's generalized forces
    d.qvel[0] = speed
    mujoco.mj_forward(m, d)
    surge = float(rest[0] - d.qfrc_passive[0])
    worst = 0.0
    for dof in h.active_dof.ravel():
        d.qvel[:] = 0.0
        d.qvel[dof] = joint_speed
        mujoco.mj_forward(m, d)
        worst = max(worst, abs(float(d.qfrc_passive[dof] - rest[dof])))
    return {"surge_drag_n": surge, "joint_drag_torque_n_m": worst}


def _hydro_runs(ctx: Context) -> dict[str, Any]:
    """Walks at :data:`HYDRO_SPEEDS` on firm mud, per :data:`HYDRO_CASES`: speed, peak and RMS torque."""

    def make() -> dict[str, Any]:
        s = _setup(ctx)
        base = QuadrupedGait(TRAJECTORY_PRESETS["walk_demo"], "walk", "walk_demo")
        out: dict[str, Any] = {}
        for v in HYDRO_SPEEDS:
            amp = stride_amplitude_for_speed(v, base.trajectory.frequency, 0.5)
            g = base.with_amplitude(amp_x=-amp)
            xml_off = ""
            for case in HYDRO_CASES:
                robot = dataclasses.replace(s.robot, hydro=_hydro_params(case))
                stance = out.get(f"{v}:off", {}).get("stance_point")
                if xml_off and stance and build_mjcf(robot, ServoParams(), s.options, stance) == xml_off:
                    out[f"{v}:{case}"] = {**out[f"{v}:off"], "same_model_as_off": True}
                    continue  # the same model: the same (deterministic) run
                ctx.step(f"quadruped multibody: hydrodynamics {case} at {v:g} m/s")
                r = simulate(robot, g, soil=_soil("firm_mud"), duration=s.duration, solver=s.options)
                if not r.ok:
                    out[f"{v}:{case}"] = {"ok": False, "reason": r.reason.label, "message": r.message}
                    continue
                peak, rms = _torques(r)
                out[f"{v}:{case}"] = {
                    "ok": True,
                    "speed_m_s": r.walking_speed(),
                    "peak_torque_n_m": peak,
                    "rms_torque_n_m": rms,
                    "peak_joint_speed_rad_s": float(r.summary()["peak_joint_speed_rad_s"]),
                    "stance_point": [float(x) for x in r.info["stance_point"]],
                }
                if case == "off":
                    xml_off = build_mjcf(robot, ServoParams(), s.options, r.info["stance_point"])
            off = out[f"{v}:off"]
            if off.get("ok"):
                out[f"{v}:loads"] = _drag_loads(s.robot, off["stance_point"], v, off["peak_joint_speed_rad_s"])
        return out

    res = ctx.memo("quadruped.mb:hydro", make)
    assert isinstance(res, dict)
    return res


def _pct(runs: dict[str, Any], v: float, case: str, key: str) -> float | None:
    """Change of ``key`` [%] from the hydrodynamics-off run at speed ``v``; None where either run failed."""
    a, b = runs[f"{v}:off"], runs[f"{v}:{case}"]
    if not (a.get("ok") and b.get("ok")) or not a[key]:
        return None
    return 100.0 * (b[key] - a[key]) / abs(a[key])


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


HYDRO = Assumption(
    "hydrodynamic loads: Morison drag with C_d 1.2 (links), 0.47 (feet), 1.05 (trunk); added mass C_a rho_w V, "
    "isotropic, in the bodies' inertia (links 1.0, feet 0.5, trunk 1.0 of its box volume); buoyancy at each body's "
    "centre of buoyancy",
    "aquarom.quadruped.multibody.hydro (module docstring: sources, what is approximated)",
)


@CLAIMS.add(
    "quadruped.mb.hydro_negligible",
    tags=("quick",),
    inputs=_INPUTS + ("section 1: gait under 0.2 m/s, hydrodynamic damping not analysed",),
    assumptions=(ROBOT, STRIDE, HYDRO),
)
def hydro_negligible(ctx: Context) -> Claim:
    runs = _hydro_runs(ctx)
    ratios: list[float] = []
    parts: list[str] = []
    for v in HYDRO_SPEEDS:
        off = runs[f"{v}:off"]
        loads = runs.get(f"{v}:loads")
        if not off.get("ok") or loads is None:
            parts.append(f"at {v:g} m/s the run without hydrodynamics failed ({off.get('reason')})")
            continue
        ratios.append(loads["joint_drag_torque_n_m"] / off["rms_torque_n_m"])
        terms = []
        for case in (*HYDRO_TERMS, "all", "control"):
            dq, dv = _pct(runs, v, case, "rms_torque_n_m"), _pct(runs, v, case, "speed_m_s")
            terms.append(
                f"{case} {'failed (' + str(runs[f'{v}:{case}'].get('reason')) + ')' if dq is None else f'{dq:+.0f}% / {dv:+.0f}%'}"
            )
        parts.append(
            f"at {v:g} m/s (walks at {off['speed_m_s']:.3f} m/s; surge drag {loads['surge_drag_n']:.2f} N, a joint "
            f"turning at the gait's peak {off['peak_joint_speed_rad_s']:.2f} rad/s feels at most "
            f"{loads['joint_drag_torque_n_m']:.3f} N m against {off['rms_torque_n_m']:.1f} N m RMS servo torque); "
            "change of the largest RMS joint torque / of the walking speed per term: " + ", ".join(terms)
        )
    ours = max(ratios) if ratios else math.nan

    def spread(case: str, key: str) -> float:
        vals = [_pct(runs, v, case, key) for v in HYDRO_SPEEDS]
        return max((abs(x) for x in vals if x is not None), default=math.nan)

    return compare_range(
        "quadruped.mb.hydro_negligible",
        paper=PAPER,
        where="Sec. 1",
        claim=(
            "hydrodynamic damping need not be analysed: the gait is slower than 0.2 m/s (Fossen's low-speed regime); "
            "ours: the drag torque on a joint at the gait's peak joint speed over the RMS servo torque, largest at "
            "0.05, 0.1, 0.2 m/s"
        ),
        paper_value="negligible below 0.2 m/s",
        our_value=ours,
        unit="-",
        low=0.0,
        high=0.05,
        why_tolerance="under 5% of the servo torque is below the model's own accuracy (DT_ACCURACY: 25% in torque)",
        note=(
            "Drag itself is small: "
            + "; ".join(parts)
            + f". The walks' changes with drag (RMS torque up to {spread('drag', 'rms_torque_n_m'):.0f}%, speed up to "
            f"{spread('drag', 'speed_m_s'):.0f}%) are of the order of the open-loop stick-slip walk's own sensitivity, "
            "not of the drag's size: the control (drag with every C_d x 1e-3, milli-newtons) moves them by up to "
            f"{spread('control', 'rms_torque_n_m'):.0f}% and {spread('control', 'speed_m_s'):.0f}%, the step size "
            "within its accurate band by up to 25% and 31% (DT_ACCURACY). "
            "Buoyancy is already in the paper's model (each body of one material: its centre of buoyancy is its centre "
            "of mass), so that term changes nothing. Added mass is not damping and does not scale with speed: the "
            "trunk's entrained water (C_a rho_w V_box = 39 kg) more than doubles its inertia in the step-to-step "
            "heave (isotropic: a flat box's heave coefficient is ~1.8, its surge one ~0.1), and the torque changes "
            f"that follow (RMS up to {spread('added_mass', 'rms_torque_n_m'):.0f}%, runs that fail are left out) are "
            "beyond that band; the paper's speed argument does not cover it."
        ),
        details={"runs": runs, "speeds_m_s": list(HYDRO_SPEEDS), "soil": "firm_mud"},
    )


DESIGN = Assumption(
    "the design gait family: a stance line at constant speed and a C1 Hermite swing (stride, lift, duty, phase "
    "offsets free), searched from a coarse grid (quick mode) then by Nelder-Mead (full mode), 2 measured cycles a run",
    "docs/guides/multibody.md: Design loop; aquarom.quadruped.multibody.design.smallest_motor_search",
)
#: the paper's motor (Table 4) and gearbox (section 4.3): 10 W at 1120 rpm behind three 1/6 stages
PAPER_MOTOR_W = 10.0


def _design_search(ctx: Context) -> list[dict[str, Any]]:
    """Per soil preset, the gait needing the smallest motor at 0.2 m/s (computed once)."""
    from .design import smallest_motor_search

    return ctx.memo(
        "quadruped.mb:design",
        lambda: smallest_motor_search(PAPER_SPEED, quick=ctx.quick, progress=ctx.step),
    )


@CLAIMS.add(
    "quadruped.mb.design.smallest_motor",
    tags=("quick",),
    inputs=_INPUTS
    + ("Table 4 motor: 10 W at 1120 rpm", "section 4.3 gearbox: three 1/6 stages", "section 4.1 0.2 m/s"),
    assumptions=(ROBOT, DESIGN),
)
def smallest_motor(ctx: Context) -> Claim:
    found = _design_search(ctx)
    rows: list[list[Any]] = []
    qualified = [f for f in found if f["qualified"]]
    for f in found:
        m, pt = f["metrics"], f["point"]
        rows.append(
            [
                f["soil"],
                pt.get("gait"),
                pt.get("stride"),
                pt.get("duty"),
                pt.get("lift"),
                pt.get("speed"),
                m["speed_m_s"],
                m["peak_torque_n_m"],
                m["peak_speed_rad_s"],
                m["motor_power_w"],
                m["motor_load"],
                m["bearing_ratio"],
                f["qualified"],
                f["evaluations"],
            ]
        )
    ctx.add_table(
        f"the gait needing the smallest motor for {PAPER_SPEED:g} m/s, per soil "
        f"({'quick mode: coarse grid only' if ctx.quick else 'grid, then Nelder-Mead'}; motor load: the design point "
        "over the paper's 10 W motor behind 6^3, > 1 does not fit)",
        [
            "soil",
            "gait",
            "stride m",
            "duty",
            "lift m",
            "commanded m/s",
            "speed m/s",
            "peak torque N m",
            "peak joint speed rad/s",
            "rated power needed W",
            "paper motor load",
            "bearing ratio",
            "reaches 0.2 m/s",
            "runs",
        ],
        rows,
    )
    best = min(qualified, key=lambda f: f["metrics"]["motor_power_w"]) if qualified else None
    ours = best["metrics"]["motor_power_w"] if best else math.nan
    per_soil = ", ".join(
        f"{f['soil']} {f['metrics']['motor_power_w']:.0f} W ({f['point'].get('gait')}, stride "
        f"{1e3 * f['point'].get('stride', math.nan):.0f} mm, duty {f['point'].get('duty', math.nan):.2f}; "
        f"{f['metrics']['peak_torque_n_m']:.1f} N m at {f['metrics']['peak_speed_rad_s']:.2f} rad/s)"
        if f["qualified"]
        else f"{f['soil']}: no searched gait reaches it (fastest {f['fastest_m_s']:.3f} m/s)"
        for f in found
    )
    fits = [f["soil"] for f in qualified if f["metrics"]["fits_motor"] == 1.0]
    gb = gearbox_output(MOTOR_PRESETS["bluerobotics-table4"], PAPER_GEARBOX)
    t_gb, w_gb = gb["torque"], gb["speed"]
    shown = qualified or found
    t_lo = min(f["metrics"]["peak_torque_n_m"] for f in shown)
    t_hi = max(f["metrics"]["peak_torque_n_m"] for f in shown)
    w_lo = min(f["metrics"]["peak_speed_rad_s"] for f in shown)
    w_hi = max(f["metrics"]["peak_speed_rad_s"] for f in shown)
    return compare_range(
        "quadruped.mb.design.smallest_motor",
        paper=PAPER,
        where="Sec. 4.3, Table 4",
        claim=(
            "the paper's 10 W motor (1120 rpm) behind three 1/6 stages drives the robot's joints for its 0.2 m/s gait: "
            "here, the gait needing the smallest motor at 0.2 m/s on each soil preset needs at most 10 W"
        ),
        paper_value=PAPER_MOTOR_W,
        our_value=ours,
        unit="W",
        low=0.0,
        high=PAPER_MOTOR_W,
        why_tolerance=(
            "a rated-point motor of power P behind an ideal ratio delivers any (torque, speed) with T omega <= P: "
            "the design point's T_peak omega_peak must be at most the motor's 10 W"
        ),
        if_differs=(
            f"The smallest rated power any searched gait needs at {PAPER_SPEED:g} m/s is {ours:.0f} W "
            f"({best['soil'] if best else '-'}), {ours / PAPER_MOTOR_W:.1f} x the paper's motor; per soil: {per_soil}. "
            f"The design points' peak joint torques ({t_lo:.1f}-{t_hi:.1f} N m) are above the {t_gb:.1f} N m the "
            f"paper's 6^3 gearbox gives at the 10 W rated point, and their peak joint speeds ({w_lo:.2f}-{w_hi:.2f} "
            f"rad/s, in the swing) above its {w_gb:.2f} rad/s; no stage count fixes both, since T omega exceeds 10 W. "
            f"The paper's motor fits {'on ' + ', '.join(fits) if fits else 'none of them'}. The paper sized it on "
            "Table 3's sub-millimetre foot motion (T_Q2 = 16.02 N m at 4.32 rpm), which does not walk at 0.2 m/s."
        ),
        details={"search": found, "quick": ctx.quick, "fits_paper_motor": fits},
    )


NATIVE = Assumption(
    "the soil law linearised at the standing load (secant stiffness W0/x0, the damper c) as MuJoCo's direct-form "
    "solref/solimp with a constant impedance 0.01 and mu_k, impratio for aquarom's stick slope where stable; and as "
    "Drake's point contact (stiffness K, Hunt-Crossley h = c/W0, mu_s, mu_k) on the same MJCF parsed by Drake, the "
    "loop closures as SAP ball constraints and the servos as PD-controlled actuators",
    "aquarom.quadruped.multibody.contact_export (module docstring and the Drake walker section: the derivation, what each engine "
    "cannot represent, what the Drake walker carries over)",
)


def _speed_gap(row: dict[str, Any], ref: float) -> float:
    """Relative speed difference of an engine's walk row from aquarom's (inf where it has no speed)."""
    v = row.get("speed_m_s", math.nan)
    return abs(v - ref) / abs(ref) if math.isfinite(v) and ref != 0 else math.inf


@CLAIMS.add(
    "quadruped.mb.native_contact",
    inputs=_INPUTS + ("section 3.2: the Simscape contact law (k, c, mu_s, mu_k, v_th)",),
    assumptions=(ROBOT, NATIVE),
)
def native_contact(ctx: Context) -> Claim:
    from .contact_export import compare_rig, compare_walk

    ctx.step("quadruped multibody: the soil law against MuJoCo's native contact and Drake (rig and walk)")
    cycles = 2 if ctx.quick else 4
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhysicalLimitWarning)
        walk = {
            r["engine"]: r for r in compare_walk("soft-clay", cycles=cycles, engines=("aquarom", "mujoco", "drake"))
        }
    rig = {r["engine"]: r for r in compare_rig("soft-clay", engines=("aquarom", "mujoco", "drake"))}
    mud = {r["engine"]: r for r in compare_rig("firm-mud", engines=("aquarom", "mujoco"))}
    aq, mj = walk["aquarom"], walk["mujoco-native"]
    dk = walk.get("drake", {"skipped": "not run"})
    ref = aq["speed_m_s"]
    # the verdict: every exported engine that ran must walk within the band (the farthest one is compared)
    ran = {"MuJoCo native": mj} | ({} if "skipped" in dk else {"Drake": dk})
    worst = max(ran, key=lambda e: _speed_gap(ran[e], ref))
    ours = ran[worst].get("speed_m_s", math.nan)

    def walk_text(name: str, r: dict[str, Any]) -> str:
        if "skipped" in r:
            return f"{name}: skipped ({r['skipped']})."
        if "status" in r:
            return f"{name}: the walk {r['status']}."
        extra = (
            f", ball-constraint closure error at most {r['max_closure_error_m']:.2g} m"
            if "max_closure_error_m" in r
            else ""
        )
        return (
            f"{name}: speed {r['speed_m_s']:.3g} m/s ({100 * (r['speed_m_s'] / ref - 1):+.0f} %), mean foot load "
            f"{r['mean_normal_n']:.3g} N, peak {r['peak_normal_n']:.3g} N, deepest penetration "
            f"{r['max_penetration_m']:.3g} m, foot slip {r['slip_speed_m_s']:.3g} m/s{extra}."
        )

    rig_dk = rig.get("drake", {})
    rig_drake = (
        f" Drake on the rig: {rig_dk['penetration_m']:.4g} m, sliding {rig_dk['slide_speed_m_s']:.3g} m/s."
        if "penetration_m" in rig_dk
        else ""
    )
    text = (
        f"Rig (a block with the robot's weight on four feet): static penetration {rig['mujoco']['penetration_m']:.4g} m "
        f"in MuJoCo against W0/K = {rig['expected']['penetration_m']:.4g} m, sliding {rig['mujoco']['slide_speed_m_s']:.3g} "
        f"against {rig['expected']['slide_speed_m_s']:.3g} m/s, creep under mu N {rig['mujoco']['creep_speed_m_s']:.3g} "
        f"against aquarom's {rig['aquarom']['creep_speed_m_s']:.3g} m/s.{rig_drake} Walk ({cycles} cycles of walk_demo "
        f"on soft clay, dt = 1 ms): aquarom's law: speed {ref:.3g} m/s, mean foot load {aq['mean_normal_n']:.3g} N, peak "
        f"{aq['peak_normal_n']:.3g} N, deepest penetration {aq['max_penetration_m']:.3g} m, foot slip "
        f"{aq['slip_speed_m_s']:.3g} m/s. {walk_text('MuJoCo native', mj)} {walk_text('Drake', dk)} MuJoCo cannot hold a "
        "foot (one friction coefficient, creep instead of stick; on the walker the stick slope is capped by stability), "
        "damps both ways, has no plastic sinkage or bearing limit; Drake's discrete solver has mu_dynamic only and a "
        "Hunt-Crossley damper. The paper's own firm mud cannot be carried over to MuJoCo: "
        f"its damper (1.166e7 N s/m) is far above MuJoCo's explicit limit, and with k = 0.62 N/m the capped contact "
        f"lets the block sink {mud['mujoco']['penetration_m']:.3g} m in 1 s (aquarom's law: "
        f"{mud['aquarom']['penetration_m']:.3g} m)."
    )

    def differs() -> str:
        out = [
            f"{e} walks at {r.get('speed_m_s', math.nan):.3g} m/s against aquarom's {ref:.3g} m/s, "
            + ("outside" if _speed_gap(r, ref) > 0.31 else "within")
            + " the 31 % band"
            for e, r in ran.items()
        ]
        why = ""
        if _speed_gap(mj, ref) > 0.31:
            why = (
                ": with one friction coefficient and no stick MuJoCo's feet creep in stance, and its speed moves with "
                "the step size (at 0.4 ms the two come within 13 %, docs/guides/multibody.md)"
            )
        if "Drake" in ran and _speed_gap(dk, ref) > 0.31:
            why += (
                "; Drake's regularised friction (mu_dynamic only) and its both-ways Hunt-Crossley damper differ from "
                "the stick-slip law"
            )
        return "; ".join(out) + why + ". " + text

    return compare_number(
        "quadruped.mb.native_contact",
        paper=PAPER,
        where="Sec. 3.2",
        claim=(
            "the paper's soil law (linear spring-damper, stick-slip friction) carried over to MuJoCo's native soft "
            "contact and to Drake's point contact walks the same gait as aquarom's law (soft clay, walk_demo, walking "
            "speed; the engine farthest from aquarom's is compared)"
        ),
        paper_value=ref,
        our_value=ours,
        unit="m/s",
        rel=0.31,
        why_tolerance="the model's own speed accuracy band (DT_ACCURACY: 31% in walking speed)",
        basis="illustration",
        note=text,
        if_differs=differs,
        details={"walk": walk, "rig_soft_clay": rig, "rig_firm_mud": mud, "compared_engine": worst},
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
    hydro = _hydro_runs(ctx)
    hrows: list[list[Any]] = []
    for v in HYDRO_SPEEDS:
        for case in HYDRO_CASES:
            r = hydro[f"{v}:{case}"]
            if not r.get("ok"):
                hrows.append([v, case, r.get("reason"), None, None, None, None])
                continue
            hrows.append(
                [
                    v,
                    case,
                    r["speed_m_s"],
                    r["peak_torque_n_m"],
                    r["rms_torque_n_m"],
                    _pct(hydro, v, case, "rms_torque_n_m"),
                    _pct(hydro, v, case, "speed_m_s"),
                ]
            )
    ctx.add_table(
        "hydrodynamic terms on the walk (firm mud; control: drag with C_d x 1e-3, the walk's own sensitivity)",
        [
            "commanded speed m/s",
            "hydro",
            "speed m/s",
            "peak torque N m",
            "RMS torque N m",
            "RMS torque change %",
            "speed change %",
        ],
        hrows,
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
