"""``aquarom reproduce aqua``: the paper's claims beside what the model gives.

The paper publishes behaviour, not parameters, so the presets are *calibrated*
(:mod:`aquarom.aqua.calibrate`) to some of its numbers with ``tau = 0.3 s`` and
``T = 1 ms`` fixed. Each claim says whether it is calibrated (true by
construction, checked here against the stored presets) or a consequence of the
model (computed, could have come out otherwise).

Each claim is one small function registered in :data:`CLAIMS` (a
:class:`~aquarom.claims.ClaimRegistry`); :data:`reproduce` is the same registry, the
provider ``aquarom reproduce aqua`` loads, and ``aquarom reproduce aqua.table1.pitch``
runs one claim. Computations that several claims share (the characterisation of a
preset, the synthetic fits) go through :meth:`Context.memo <aquarom.claims.Context.memo>`.
Claims tagged ``quick`` need only the presets' characterisation (seconds); the others fit
synthetic logs (``fit``) or search a parameter grid (``slow``). Claims tagged ``calibrated``
are true by construction of the stored presets (a calibration target, checked): their verdict is
``calibrated``, and every claim names the preset calibrations it rests on (:data:`PITCH_PRESET`,
:data:`ROLL_PRESET`, :data:`YAW_PRESET`) and our assumptions (:data:`TEXT_READING`, ...), so that a
calibrated value is never counted as reproduced. Claims on synthetic logs are ``illustrated``.
"""

from __future__ import annotations

import math
from typing import Any, cast

import numpy as np
from scipy.optimize import brentq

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
from .calibrate import TARGETS, build_model
from .characterization import Characterization, StepResponse, characterize, step_responses
from .gait import MiddleOffsetGait
from .identify import DampingComparison, FitResult, compare_damping, fit
from .logs import Experiment, experiment_from_arrays
from .params import PAPER_PERIOD, PAPER_TAU, PRESETS, AxisModel
from .plots import plot_characterization, plot_fit
from .synth import ImuNoise, synthesize

__all__ = ["CLAIMS", "reproduce", "PAPER"]

#: The paper's file name, as every claim names it.
PAPER = refs.AQUA.file
CAL = "Calibrated (true by construction of the preset, checked here): "
CONS = "Consequence of the model (not calibrated): "

#: The AQUA claims, in report order.
CLAIMS = ClaimRegistry(
    "aqua", title="AQUA six-flipper robot: per-axis rotational model (Giguere, Prahacs & Dudek)", paper=refs.AQUA
)
#: The provider ``aquarom reproduce aqua`` runs (the registry itself).
reproduce = CLAIMS

# -- provenance: what each preset was calibrated to, and our assumptions ----------------------------
_CAL_SRC = "aquarom.aqua.calibrate.TARGETS (python -m aquarom.aqua.calibrate); docs/guides/aqua.md: Presets"
_README = "docs/guides/aqua.md"


def _cal(parameter: str, to: str, figure: str) -> Calibrated:
    return Calibrated(parameter, (to,), figure, _CAL_SRC)


CAL_PITCH_RT = _cal(
    "pitch preset: damping c_eq (and s, kappa) solved for the 100 % response time",
    "aqua.text.pitch_response_time",
    "section III (pitch response time 250 ms)",
)
CAL_ROLL_RT = _cal(
    "roll preset: damping c_eq (and s, kappa) solved for the 100 % response time",
    "aqua.text.roll_response_time",
    "section III (roll response time around 200 ms)",
)
CAL_YAW_RT = _cal(
    "yaw preset: damping c_eq solved for the mean response time over +-25/50/100 %",
    "aqua.table1.yaw",
    "Table I, section III (yaw average response time 1300 ms)",
)
CAL_PITCH_K1 = _cal(
    "pitch preset: K1 from the maximum rate at 100 %",
    "aqua.fig3.pitch_max_rate",
    "section III, Fig. 3 (pitch 20 deg/s)",
)
CAL_ROLL_K1 = _cal(
    "roll preset: K1 from the maximum rate at 100 %",
    "aqua.fig3.roll_max_rate",
    "section III, Fig. 3 (roll exceeding 90 deg/s)",
)
CAL_YAW_K1 = _cal(
    "yaw preset: K1 from the maximum rate at 100 %", "aqua.fig3.yaw_max_rate", "section III, Fig. 3 (yaw ~12 deg/s)"
)
CAL_PITCH_LIN = _cal(
    "pitch preset: s = T_sat / (K1 theta_max) >= 1 imposed", "aqua.fig3.pitch_linear", "Fig. 3 (pitch fairly linear)"
)
CAL_ROLL_LIN = _cal(
    "roll preset: s = T_sat / (K1 theta_max) >= 1 imposed", "aqua.fig3.roll_linear", "Fig. 3 (roll fairly linear)"
)
CAL_YAW_KNEE = _cal(
    "yaw preset: s = T_sat / (K1 theta_max) = 0.75",
    "aqua.yaw.saturation_over_75",
    "section III (yaw saturation over 75 %)",
)
PITCH_PRESET = (CAL_PITCH_RT, CAL_PITCH_K1, CAL_PITCH_LIN)
ROLL_PRESET = (CAL_ROLL_RT, CAL_ROLL_K1, CAL_ROLL_LIN)
YAW_PRESET = (CAL_YAW_RT, CAL_YAW_K1, CAL_YAW_KNEE)
#: the pitch-quadratic preset has the pitch preset's targets
QUAD_PRESET = tuple(
    Calibrated("pitch-quadratic " + c.parameter[len("pitch ") :], c.to, c.figure, c.source) for c in PITCH_PRESET
)

PAPER_FILTER = "tau = 0.3 s, T = 1 ms (section II-B)"
TEXT_READING = Assumption(
    "response times follow the text of section III (pitch 250 ms, roll 200 ms), not Table I (which swaps them)",
    _README + ": Presets; claim aqua.response_time.table_vs_text",
    ("Table I reading: presets 'pitch-table1' (200 ms) and 'roll-table1' (250 ms)",),
)
SURFACE_ANGLE = Assumption("100 % command = 30 deg surface angle", _README + ": Assumed gait values")
ROLL_RATE = Assumption(
    "roll maximum rate 95 deg/s (our reading of 'exceeding 90 deg/s')", "aquarom.aqua.calibrate.TARGETS['roll']"
)
YAW_K2 = Assumption("yaw K2 = 0 ('K2 will be very small', section V-F)", "aquarom.aqua.calibrate (procedure, step 3)")
INERTIA = Assumption(
    "I = 1 kg m^2, so M_off = -0.03 is read in N m (rad/s^2)",
    _README + ": Scale",
    ("M_off read in deg/s^2",),
)
YAW_AMPLITUDE = Assumption(
    "100 % yaw changes the flipper amplitude by +-30 deg around the nominal 30 deg", _README + ": Assumed gait values"
)
SYNTHETIC = Assumption(
    "synthetic logs of our own preset with IMU noise (0.3 deg white, 1 deg bias, 100 Hz) stand in for the robot's logs",
    _README + ": fit; the paper's logs are not published",
)
QUADRATIC = Assumption(
    "a robot with purely quadratic damping (preset 'pitch-quadratic') stands for section VI's 'more squared' damping",
    _README + ": Extensions",
)

_CHARACTERISED = ("pitch", "roll", "yaw", "pitch-table1", "roll-table1", "pitch-quadratic")
_HOLD = (1.0, 2.0)


# ---------------------------------------------------------------------------------------------
# shared computations


def _characterization(ctx: Context, name: str) -> Characterization:
    """The characterisation of preset ``name`` (once per run)."""
    return ctx.memo(f"aqua:characterize:{name}", lambda: characterize(PRESETS[name]))


def _rt(ctx: Context, name: str, cmd: float) -> float:
    """Response time [s] of preset ``name`` to a step to ``cmd`` [%]."""
    return _characterization(ctx, name).response(cmd).response_time


def _duration(ctx: Context) -> float:
    """Length of the synthetic logs [s]."""
    return 20.0 if ctx.quick else 30.0


def _exp(
    model: AxisModel,
    seed: int,
    level: float | list[float],
    duration: float,
    hold: tuple[float, float],
    kind: str = "doublets",
    rate_hz: float = 100.0,
    noise: ImuNoise | None = None,
) -> Experiment:
    """A synthetic IMU log of ``model`` (the paper's manoeuvres, IMU noise)."""
    df = synthesize(
        model,
        duration=duration,
        level=level,
        kind=kind,
        hold=hold,
        gap=(0.5, 1.5),
        rate_hz=rate_hz,
        noise=noise,
        seed=seed,
    )
    return experiment_from_arrays(
        df.time_s, df.command_pct, df.angle_deg, df.rate_deg_s, name=f"synthetic-{model.axis}-{seed}"
    )


def _perturbed(model: AxisModel, factor: float = 1.25) -> AxisModel:
    """A deliberately wrong starting point: every free gain off by ``factor``."""
    f, b = model.flipper, model.body
    return model.replace(
        **{
            "body.c1": b.c1 * factor,
            "flipper.k1": f.k1 / factor,
            "flipper.k2": f.k2 * factor,
            "flipper.t_sat": f.t_sat * factor,
            "flipper.m_off": 0.0,
        }
    )


def _pitch_fits(ctx: Context) -> dict[float, FitResult]:
    """Section V: the pitch preset fitted to synthetic +-100 % and +-50 % logs from a perturbed start."""

    def compute() -> dict[float, FitResult]:
        ctx.step("aqua: fitting synthetic pitch logs (section V)")
        pitch = PRESETS["pitch"]
        dur = _duration(ctx)
        fits = {}
        for level, seeds in ((100.0, (1, 2)), (50.0, (3, 4))):
            est = [_exp(pitch, seeds[0], level, dur, _HOLD)]
            val = [_exp(pitch, seeds[1], level, dur, _HOLD)]
            fits[level] = fit(est, _perturbed(pitch), validate=val)
        return fits

    return ctx.memo("aqua:fits:pitch", compute)


def _quadratic_logs(ctx: Context) -> tuple[list[Experiment], list[Experiment]]:
    """Synthetic 100 % and 50 % logs of the quadratic-damping robot (preset 'pitch-quadratic')."""

    def compute() -> tuple[list[Experiment], list[Experiment]]:
        quad = PRESETS["pitch-quadratic"]
        dur = _duration(ctx)
        return [_exp(quad, 11, 100.0, dur, _HOLD)], [_exp(quad, 12, 50.0, dur, _HOLD)]

    return ctx.memo("aqua:logs:pitch-quadratic", compute)


def _adjusted_25(ctx: Context) -> tuple[StepResponse, StepResponse]:
    """The 25 % step of the pitch preset and of the paper's 25 % adjustment (K1 -15 %, K2 -50 %)."""

    def compute() -> tuple[StepResponse, StepResponse]:
        pitch = PRESETS["pitch"]
        adj = pitch.replace(**{"flipper.k1": 0.85 * pitch.flipper.k1, "flipper.k2": 0.5 * pitch.flipper.k2})
        return _characterization(ctx, "pitch").response(25.0), step_responses(adj, [25.0])[0]

    return ctx.memo("aqua:adjusted-25", compute)


# ---------------------------------------------------------------------------------------------
# material: tables and figures of the characterisation


@CLAIMS.material
def characterisation_material(ctx: Context) -> None:
    """Steady rate and response time per command (tables, figures) and the table of calibrated presets."""
    ctx.step("aqua: characterising the presets")
    for name in ("pitch", "roll", "yaw"):
        ch = _characterization(ctx, name)
        ctx.add_table(
            f"{name} preset: steady rate and response time against command",
            ["command %", "steady rate deg/s", "response time ms", "overshoot %", "surface limited"],
            [
                [r.command_pct, math.degrees(r.steady_rate), 1000 * r.response_time, r.overshoot_pct, r.surface_limited]
                for r in ch.responses
            ],
        )
        try:
            fig = plot_characterization(ch, PRESETS[name])
        except ImportError:  # pragma: no cover - matplotlib missing
            continue
        ctx.add_figure(
            fig,
            f"aqua_{name}_characterisation",
            f"{name} preset: steady rate against command (cf. Fig. 3), response time against command, step responses",
        )
    ctx.add_table(
        "calibrated presets (I = 1 kg m^2, tau = 0.3 s, T = 1 ms, surface angle 30 deg at 100 %)",
        ["preset", "C1", "C2", "K1", "K2", "T_sat", "M_off", "s = T_sat/(K1 theta_max)", "kappa", "targets"],
        [
            [
                n,
                m.body.c1,
                m.body.c2,
                m.flipper.k1,
                m.flipper.k2,
                m.flipper.t_sat,
                m.flipper.m_off,
                m.flipper.t_sat / (m.flipper.k1 * m.surface_angle_max),
                m.flipper.k2 * m.surface_angle_max / (m.flipper.k1 * m.filter.tau**2),
                f"{TARGETS[n].max_rate_deg_s:g} deg/s, {1000 * TARGETS[n].response_time_s:g} ms at {list(TARGETS[n].response_commands_pct)} %",
            ]
            for n, m in ((n, PRESETS[n]) for n in PRESETS)
        ],
    )


# ---------------------------------------------------------------------------------------------
# Table I and section III: response times


@CLAIMS.add(
    "aqua.response_time.table_vs_text",
    tags=("quick",),
    inputs=("Table I response times", "section III response times"),
    calibrated=(CAL_PITCH_RT, CAL_ROLL_RT),
)
def response_time_table_vs_text(ctx: Context) -> Claim:
    """Table I and the text of section III swap the pitch and roll response times."""
    return inconsistent(
        "aqua.response_time.table_vs_text",
        paper=PAPER,
        where="Table I vs section III",
        claim="response times of pitch and roll",
        paper_value={"Table I": {"pitch_ms": 200, "roll_ms": 250}, "section III": {"roll_ms": 200, "pitch_ms": 250}},
        our_value={
            "pitch_ms (preset 'pitch')": 1000 * _rt(ctx, "pitch", 100.0),
            "roll_ms (preset 'roll')": 1000 * _rt(ctx, "roll", 100.0),
        },
        unit="ms",
        explanation=(
            "The paper contradicts itself: Table I gives pitch 200 ms and roll 250 ms, the text of section III "
            "roll 'around 200 ms' and pitch 'still an excellent response time (250 ms)'. We follow the text: "
            "its two statements agree with each other ('still' marks pitch as the slower one) and section VI "
            "says the roll body 'starts rotation much faster'. Presets 'pitch-table1' and 'roll-table1' follow Table I instead."
        ),
    )


def _table1(ctx: Context, axis: str, table_ms: float, text_ms: float) -> Claim:
    ours = 1000 * _rt(ctx, axis, 100.0)
    return compare_number(
        f"aqua.table1.{axis}",
        paper=PAPER,
        where="Table I",
        claim=f"{axis} response time (to within 10 % of the steady rate)",
        paper_value=table_ms,
        our_value=ours,
        unit="ms",
        rel=0.05,
        why_tolerance="5 %: the paper gives round numbers (50 ms steps)",
        if_differs=(
            f"Our '{axis}' preset follows the text's {text_ms:g} ms (the table and the text disagree, see "
            f"aqua.response_time.table_vs_text); preset '{axis}-table1' is calibrated to Table I and gives "
            f"{1000 * _rt(ctx, axis + '-table1', 100.0):.1f} ms at 100 %."
        ),
        details={"preset": axis, "command_pct": 100, f"{axis}-table1_ms": 1000 * _rt(ctx, axis + "-table1", 100.0)},
        sensitivity=[_table1_reading(ctx, axis, table_ms, basis="calibrated")],
    )


def _table1_reading(ctx: Context, axis: str, paper_ms: float, *, basis: str) -> Any:
    """The verdict against ``paper_ms`` (5 %) of preset ``<axis>-table1``, calibrated to Table I's response time."""
    t1 = 1000 * _rt(ctx, axis + "-table1", 100.0)
    return sensitivity(
        TEXT_READING.name,
        TEXT_READING.alternatives[0],
        agrees=abs(t1 - paper_ms) <= 0.05 * paper_ms,
        basis=basis,
        our_value=t1,
        note=f"preset '{axis}-table1' at 100 % [ms]"
        + (
            "; it is calibrated to this figure"
            if basis == "calibrated"
            else "; calibrated to Table I, not to this figure"
        ),
    )


def _text_response_time(ctx: Context, axis: str, text_ms: float) -> Claim:
    return compare_number(
        f"aqua.text.{axis}_response_time",
        paper=PAPER,
        where="section III",
        claim=f"{axis} response time (text)",
        paper_value=text_ms,
        our_value=1000 * _rt(ctx, axis, 100.0),
        unit="ms",
        rel=0.05,
        why_tolerance="5 %: round numbers in the text",
        note=CAL + "the preset's response time at 100 % command was solved to equal this value.",
        if_differs="the stored preset no longer meets its calibration target; re-run python -m aquarom.aqua.calibrate",
        details={"command_pct": 100},
        sensitivity=[_table1_reading(ctx, axis, text_ms, basis="paper")],
    )


@CLAIMS.add(
    "aqua.table1.pitch",
    tags=("quick",),
    basis="calibrated",
    inputs=("Table I pitch 200 ms", PAPER_FILTER),
    calibrated=PITCH_PRESET,
    assumptions=(TEXT_READING, SURFACE_ANGLE),
)
def table1_pitch(ctx: Context) -> Claim:
    """Table I's pitch response time (200 ms) against the 'pitch' preset (the text's 250 ms)."""
    return _table1(ctx, "pitch", table_ms=200.0, text_ms=250.0)


@CLAIMS.add(
    "aqua.text.pitch_response_time",
    tags=("quick", "calibrated"),
    basis="calibrated",
    inputs=(PAPER_FILTER,),
    calibrated=PITCH_PRESET,
    assumptions=(TEXT_READING, SURFACE_ANGLE),
)
def text_pitch_response_time(ctx: Context) -> Claim:
    """Section III's pitch response time (250 ms): a calibration target."""
    return _text_response_time(ctx, "pitch", text_ms=250.0)


@CLAIMS.add(
    "aqua.table1.roll",
    tags=("quick",),
    basis="calibrated",
    inputs=("Table I roll 250 ms", PAPER_FILTER),
    calibrated=ROLL_PRESET,
    assumptions=(TEXT_READING, SURFACE_ANGLE, ROLL_RATE),
)
def table1_roll(ctx: Context) -> Claim:
    """Table I's roll response time (250 ms) against the 'roll' preset (the text's 200 ms)."""
    return _table1(ctx, "roll", table_ms=250.0, text_ms=200.0)


@CLAIMS.add(
    "aqua.text.roll_response_time",
    tags=("quick", "calibrated"),
    basis="calibrated",
    inputs=(PAPER_FILTER,),
    calibrated=ROLL_PRESET,
    assumptions=(TEXT_READING, SURFACE_ANGLE, ROLL_RATE),
)
def text_roll_response_time(ctx: Context) -> Claim:
    """Section III's roll response time (200 ms): a calibration target."""
    return _text_response_time(ctx, "roll", text_ms=200.0)


@CLAIMS.add(
    "aqua.table1.yaw",
    tags=("quick", "calibrated"),
    basis="calibrated",
    inputs=(PAPER_FILTER, "M_off = -0.03 (section V-F)"),
    calibrated=YAW_PRESET,
    assumptions=(YAW_K2, SURFACE_ANGLE),
)
def table1_yaw(ctx: Context) -> Claim:
    """The yaw average response time of 1300 ms over the tested commands: a calibration target."""
    yaw_cmds = [25.0, 50.0, 100.0, -25.0, -50.0, -100.0]
    yaw_mean = 1000 * float(np.mean([_rt(ctx, "yaw", c) for c in yaw_cmds]))
    return compare_number(
        "aqua.table1.yaw",
        paper=PAPER,
        where="Table I, section III",
        claim="yaw average response time",
        paper_value=1300.0,
        our_value=yaw_mean,
        unit="ms",
        rel=0.05,
        why_tolerance="5 %: round number ('an average response time of 1300 ms')",
        note=CAL + "mean over +-25/50/100 % (the tested commands). Per command it ranges "
        f"{1000 * min(_rt(ctx, 'yaw', c) for c in yaw_cmds):.0f}-{1000 * max(_rt(ctx, 'yaw', c) for c in yaw_cmds):.0f} ms "
        "(shorter at 100 %, where the torque limit caps the surface angle early).",
        if_differs="the stored preset no longer meets its calibration target",
        details={f"{c:g}": 1000 * _rt(ctx, "yaw", c) for c in yaw_cmds},
    )


# ---------------------------------------------------------------------------------------------
# the response time depends on the command


def _all_commands(ctx: Context, axis: str) -> Claim:
    ch = _characterization(ctx, axis)
    target = 1000 * TARGETS[axis].response_time_s
    per = {f"{c:g}": 1000 * _rt(ctx, axis, c) for c in (25.0, 50.0, 75.0, 100.0)}
    worst = max(per[k] for k in ("25", "50", "100"))
    t1_target = 1000 * TARGETS[axis + "-table1"].response_time_s
    t1_worst = max(1000 * _rt(ctx, axis + "-table1", c) for c in (25.0, 50.0, 100.0))
    return compare_range(
        f"aqua.response_time.{axis}_all_commands",
        paper=PAPER,
        where="Table I, section III",
        claim=f"one {axis} response time ({target:g} ms) for the tested commands 25/50/100 %",
        paper_value=target,
        our_value=worst,
        unit="ms",
        low=0.8 * target,
        high=1.2 * target,
        why_tolerance="+-20 % around the reported figure for the slowest tested command",
        if_differs=(
            CONS + f"the calibrated preset meets {target:g} ms at 100 % only; at 25/50/75 % it gives "
            f"{per['25']:.0f}/{per['50']:.0f}/{per['75']:.0f} ms. The transient moment K2 theta_dot|theta_dot| "
            "scales with the square of the command and K1 theta linearly, so the shape of the step response, "
            "and with it the response time, changes with the command level (see the response-time curve "
            "figure); the paper reports one number per axis."
        ),
        details={
            "response_time_ms": per,
            "curve_command_pct": ch.curve_commands.tolist(),
            "curve_response_time_ms": (1000 * ch.curve_response_time).tolist(),
        },
        sensitivity=[
            sensitivity(
                TEXT_READING.name,
                TEXT_READING.alternatives[0],
                agrees=0.8 * t1_target <= t1_worst <= 1.2 * t1_target,
                our_value=t1_worst,
                note=f"slowest of 25/50/100 % of preset '{axis}-table1' [ms] against Table I's {t1_target:g} ms +-20 %",
            )
        ],
    )


@CLAIMS.add(
    "aqua.response_time.pitch_all_commands",
    tags=("quick",),
    inputs=(PAPER_FILTER, "tested commands 25/50/100 % (section III)"),
    calibrated=PITCH_PRESET,
    assumptions=(TEXT_READING, SURFACE_ANGLE),
)
def pitch_all_commands(ctx: Context) -> Claim:
    """One pitch response time for every tested command? (the preset meets it at 100 % only)"""
    return _all_commands(ctx, "pitch")


@CLAIMS.add(
    "aqua.response_time.roll_all_commands",
    tags=("quick",),
    inputs=(PAPER_FILTER, "tested commands 25/50/100 % (section III)"),
    calibrated=ROLL_PRESET,
    assumptions=(TEXT_READING, SURFACE_ANGLE, ROLL_RATE),
)
def roll_all_commands(ctx: Context) -> Claim:
    """One roll response time for every tested command? (the preset meets it at 100 % only)"""
    return _all_commands(ctx, "roll")


@CLAIMS.add(
    "aqua.response_time.best_uniform",
    tags=("slow",),
    inputs=(PAPER_FILTER, "Fig. 3 linear steady rates", "tested commands 25/50/100 %"),
    assumptions=(SURFACE_ANGLE,),
)
def best_uniform(ctx: Context) -> Claim:
    """The smallest worst-case response time over 25/50/100 % that any parameter set on a grid achieves."""
    ctx.step("aqua: searching the parameter space for a command-independent response time")
    quick = ctx.quick
    best: tuple[float, dict[str, Any] | None] = (math.inf, None)
    c_grid = np.geomspace(4, 60, 8 if quick else 14)
    s_grid = (1.0, 1.25, 2.0) if quick else (1.0, 1.1, 1.25, 1.5, 2.0, 3.0)
    k_grid = np.geomspace(0.5, 60, 10 if quick else 16)
    for c in c_grid:
        for s in s_grid:
            for k in k_grid:
                m = build_model(TARGETS["pitch"], float(c), float(s), float(k))
                try:
                    rts = [r.response_time for r in step_responses(m, [25.0, 50.0, 100.0])]
                except Exception:  # noqa: BLE001 - a candidate that does not settle is not a solution
                    continue
                if max(rts) < best[0]:
                    best = (
                        max(rts),
                        {
                            "c_eq": float(c),
                            "s": float(s),
                            "kappa": float(k),
                            "response_time_ms": [1000 * x for x in rts],
                        },
                    )
    return compare_range(
        "aqua.response_time.best_uniform",
        paper=PAPER,
        where="Table I with Fig. 3",
        claim="a response time <= 250 ms at every tested command (25/50/100 %) with one parameter set per axis, steady rate linear (Fig. 3)",
        paper_value="<= 250 ms",
        our_value=1000 * best[0],
        unit="ms",
        low=0.0,
        high=250.0 * 1.2,
        why_tolerance="the slower of Table I's pitch/roll figures plus 20 %",
        if_differs=(
            CONS
            + f"over a grid of {len(c_grid) * len(s_grid) * len(k_grid)} parameter sets (damping, T_sat >= K1 theta_max "
            f"so that Fig. 3 stays linear, transient ratio kappa) with tau = 0.3 s, the smallest possible worst-case "
            f"response time over 25/50/100 % is {1000 * best[0]:.0f} ms (at {best[1]}); the response time is "
            "independent of the maximum rate (K1, K2, T_sat scale with it), so this holds for pitch and roll alike. "
            "Table I's figures can be met at one command (the presets: at 100 %), not at all tested commands at once."
        ),
        details={"best": best[1]},
    )


@CLAIMS.add("aqua.transient.needed_for_fast_axes", tags=("quick",), inputs=(PAPER_FILTER, "K2 ~ 0 (section V-F)"))
def transient_needed_for_fast_axes(ctx: Context) -> Claim:
    """With K2 = 0 the response is the filter's own, far slower than 300 ms."""
    m0 = build_model(TARGETS["pitch"], 400.0, 1.0, 0.0)
    rt0 = step_responses(m0, [100.0])[0].response_time
    return compare_range(
        "aqua.transient.needed_for_fast_axes",
        paper=PAPER,
        where="sections V-F and VI",
        claim="without the transient moment (K2 ~ 0, as for yaw) the response is much slower than the < 300 ms of pitch and roll",
        paper_value="> 300 ms without K2",
        our_value=1000 * rt0,
        unit="ms",
        low=300.0,
        high=math.inf,
        why_tolerance="the paper's 'less than 300 ms' for pitch and roll",
        note=CONS + f"with K2 = 0, T_sat >= K1 theta_max and a body 400 times faster than 1/s, the response time is "
        f"{1000 * rt0:.0f} ms, the filter's own tau ln 10 = {1000 * PAPER_TAU * math.log(10):.0f} ms: "
        "with tau = 0.3 s a 200-250 ms response needs the transient moment (and the torque limit to tame it).",
        if_differs="the filtered command alone settles faster than expected",
        details={"tau_ln10_ms": 1000 * PAPER_TAU * math.log(10)},
    )


# ---------------------------------------------------------------------------------------------
# Fig. 3: steady rates


def _max_rate(ctx: Context, axis: str, paper_v: float | str, lo: float, hi: float, why: str) -> Claim:
    ours = math.degrees(_characterization(ctx, axis).response(100.0).steady_rate)
    return compare_range(
        f"aqua.fig3.{axis}_max_rate",
        paper=PAPER,
        where="section III, Fig. 3",
        claim=f"{axis} maximum rate",
        paper_value=paper_v,
        our_value=ours,
        unit="deg/s",
        low=lo,
        high=hi,
        why_tolerance=why,
        note=CAL + "K1 is solved from the maximum rate at 100 %.",
        if_differs="the stored preset no longer meets its calibration target",
    )


def _linear(ctx: Context, axis: str) -> Claim:
    lin = _characterization(ctx, axis).linearity
    dev = max(abs(v - 1.0) for v in lin.values())
    return compare_range(
        f"aqua.fig3.{axis}_linear",
        paper=PAPER,
        where="Fig. 3, section III",
        claim=f"{axis} steady rate fairly linear in the command",
        paper_value="fairly linear",
        our_value=dev,
        unit="-",
        low=0.0,
        high=0.1,
        why_tolerance="largest relative deviation of the steady rate from the line through the 25 % point, below 10 %",
        note=CAL + "imposed through T_sat >= K1 theta_max (no steady-state saturation up to 100 %) and linear damping.",
        if_differs="the steady rate is not linear",
        details={"ratio_to_line": {str(k): v for k, v in lin.items()}},
    )


@CLAIMS.add(
    "aqua.fig3.pitch_max_rate",
    tags=("quick", "calibrated"),
    basis="calibrated",
    calibrated=(CAL_PITCH_K1,),
    assumptions=(SURFACE_ANGLE,),
)
def fig3_pitch_max_rate(ctx: Context) -> Claim:
    """Pitch maximum rate 20 deg/s: a calibration target."""
    return _max_rate(ctx, "pitch", 20.0, 19.0, 21.0, "+-5 %: 'stood at 20 deg/s'")


@CLAIMS.add("aqua.fig3.pitch_linear", tags=("quick", "calibrated"), basis="calibrated", calibrated=(CAL_PITCH_LIN,))
def fig3_pitch_linear(ctx: Context) -> Claim:
    """The pitch steady rate is linear in the command (Fig. 3)."""
    return _linear(ctx, "pitch")


@CLAIMS.add(
    "aqua.fig3.roll_max_rate",
    tags=("quick", "calibrated"),
    basis="calibrated",
    calibrated=(CAL_ROLL_K1,),
    assumptions=(SURFACE_ANGLE, ROLL_RATE),
)
def fig3_roll_max_rate(ctx: Context) -> Claim:
    """Roll maximum rate 'exceeding 90 deg/s': a calibration target."""
    return _max_rate(
        ctx, "roll", "exceeding 90", 90.0, 100.0, "'exceeding 90 deg/s' read as 90-100 deg/s (preset target: 95)"
    )


@CLAIMS.add("aqua.fig3.roll_linear", tags=("quick", "calibrated"), basis="calibrated", calibrated=(CAL_ROLL_LIN,))
def fig3_roll_linear(ctx: Context) -> Claim:
    """The roll steady rate is linear in the command (Fig. 3)."""
    return _linear(ctx, "roll")


def _yaw_rates(ctx: Context) -> dict[float, float]:
    """Steady yaw rate [deg/s] per command [%]."""
    yaw = _characterization(ctx, "yaw")
    return {
        c: math.degrees(yaw.response(c).steady_rate) for c in (25.0, 50.0, 75.0, 100.0, -25.0, -50.0, -75.0, -100.0)
    }


def _yaw_max(ctx: Context) -> float:
    """Mean magnitude of the +-100 % yaw rates [deg/s]."""
    r = _yaw_rates(ctx)
    return 0.5 * (abs(r[100.0]) + abs(r[-100.0]))


@CLAIMS.add(
    "aqua.fig3.yaw_max_rate",
    tags=("quick", "calibrated"),
    basis="calibrated",
    inputs=("M_off = -0.03 (section V-F)",),
    calibrated=(CAL_YAW_K1,),
    assumptions=(SURFACE_ANGLE, INERTIA),
)
def fig3_yaw_max_rate(ctx: Context) -> Claim:
    """Yaw maximum rate approximately 12 deg/s: a calibration target."""
    r = _yaw_rates(ctx)
    return compare_number(
        "aqua.fig3.yaw_max_rate",
        paper=PAPER,
        where="section III, Fig. 3",
        claim="yaw maximum rate approximately 12 deg/s",
        paper_value=12.0,
        our_value=_yaw_max(ctx),
        unit="deg/s",
        rel=0.1,
        why_tolerance="10 %: 'approximately'",
        note=CAL + f"mean magnitude of +-100 % ({r[100.0]:.2f} and {r[-100.0]:.2f} deg/s; the offset shifts both).",
        if_differs="the stored preset no longer meets its calibration target",
        details={"steady_rate_deg_s": {f"{k:g}": v for k, v in r.items()}},
    )


@CLAIMS.add("aqua.yaw.saturation_over_75", tags=("quick", "calibrated"), basis="calibrated", calibrated=(CAL_YAW_KNEE,))
def yaw_saturation_over_75(ctx: Context) -> Claim:
    """The yaw rate saturates above 75 %: a calibration target."""
    r = _yaw_rates(ctx)
    yaw = _characterization(ctx, "yaw")
    return compare_range(
        "aqua.yaw.saturation_over_75",
        paper=PAPER,
        where="section III",
        claim="yaw saturation for commands over 75 %",
        paper_value="saturation over 75 %",
        our_value=(r[100.0] - r[75.0]) / (r[75.0] - r[50.0]),
        unit="-",
        low=-0.1,
        high=0.1,
        why_tolerance="rate gain from 75 to 100 % relative to that from 50 to 75 %: ~0 when saturated (1 would be linear)",
        note=CAL + f"T_sat = 0.75 K1 theta_max puts the knee at {yaw.saturation_command_pct:.1f} %.",
        if_differs="the stored preset no longer saturates above 75 %",
    )


@CLAIMS.add(
    "aqua.fig3.yaw_saturation_caption",
    tags=("quick",),
    inputs=("tested commands 25/50/100 %", "Fig. 3 caption"),
    calibrated=YAW_PRESET,
)
def fig3_yaw_saturation_caption(ctx: Context) -> Claim:
    """Fig. 3's caption ('past 50 %') and the text ('over 75 %') agree once the 75 % test is counted."""
    r = _yaw_rates(ctx)
    off0 = math.degrees(_characterization(ctx, "yaw").offset_rate)
    gain_100_vs_line = (r[100.0] - off0) / (2.0 * (r[50.0] - off0))
    on_line_75 = abs((r[75.0] - off0) - 1.5 * (r[50.0] - off0)) < 0.05 * abs(r[75.0] - off0)
    return compare_exact(
        "aqua.fig3.yaw_saturation_caption",
        paper=PAPER,
        where="Fig. 3 caption vs section III",
        claim="yaw 'shows some saturation past 50 %' (caption) and 'saturation over 75 %' (text)",
        paper_value=True,
        our_value=bool(gain_100_vs_line < 0.9 and on_line_75),
        note=CONS
        + f"with a knee at 75 % the paper's test points 25/50/100 % show the 100 % rate at {gain_100_vs_line:.2f} of "
        "the line through 50 %, i.e. 'saturation past 50 %' for the figure, while the 75 % rate is still on the line. "
        "The caption and the text agree once the 75 % test (Fig. 10) is taken into account.",
        if_differs="the yaw preset's saturation does not show between 50 and 100 %",
        details={"r100_over_2r50": gain_100_vs_line},
    )


@CLAIMS.add("aqua.yaw.amplitude_at_knee", tags=("quick",), calibrated=(CAL_YAW_KNEE,), assumptions=(YAW_AMPLITUDE,))
def yaw_amplitude_at_knee(ctx: Context) -> Claim:
    """The flipper amplitude at the yaw knee is near the paper's ~50 deg (an assumed amplitude change per 100 %)."""
    yaw = _characterization(ctx, "yaw")
    gait = MiddleOffsetGait()
    sat = yaw.saturation_command_pct
    assert sat is not None
    amp_knee = math.degrees(float(gait.outer_amplitude(sat)))
    return compare_number(
        "aqua.yaw.amplitude_at_knee",
        paper=PAPER,
        where="section III",
        claim="yaw saturates where the flipper amplitude exceeds ~50 deg (~1.7 x the nominal 30 deg)",
        paper_value=50.0,
        our_value=amp_knee,
        unit="deg",
        rel=0.1,
        why_tolerance="10 %: '~1.7 times'",
        note="Depends on an assumption: 100 % yaw changes the amplitude by +-30 deg (not given in the paper); the outer "
        f"amplitude at the 75 % knee is then {amp_knee:.1f} deg ({amp_knee / 30:.2f} x nominal); 50 deg would be reached at "
        f"{gait.command_for_outer_amplitude(math.radians(50)):.0f} % command.",
        if_differs="the assumed amplitude change per 100 % yaw does not put 50 deg near the knee",
    )


@CLAIMS.add(
    "aqua.yaw.offset",
    tags=("quick",),
    inputs=("M_off = -0.03 (section V-F)",),
    calibrated=YAW_PRESET,
    assumptions=(INERTIA, YAW_K2),
)
def yaw_offset(ctx: Context) -> Claim:
    """The paper's M_off = -0.03 gives a small negative yaw rate offset."""
    ymax = _yaw_max(ctx)
    off = math.degrees(_characterization(ctx, "yaw").offset_rate)
    yaw_model = PRESETS["yaw"]
    deg_reading = yaw_model.flipper.m_off / yaw_model.body.c1
    return compare_range(
        "aqua.yaw.offset",
        paper=PAPER,
        where="section V-F",
        claim="a small moment offset (-0.03) consistent with the yaw rate offset of Fig. 3",
        paper_value="M_off = -0.03 (no unit given), 'small'",
        our_value=off / ymax,
        unit="offset rate / maximum rate",
        low=-0.15,
        high=0.0,
        why_tolerance="'small': a negative rate offset of at most 15 % of the maximum rate (Fig. 3's values are not in the text)",
        note=(
            f"M_off = -0.03 is the paper's value, kept as is. With I = 1 kg m^2 it is -0.03 N m = -0.03 rad/s^2 and gives a "
            f"rate offset M_off/C1 = {off:.2f} deg/s ({100 * off / ymax:.1f} % of the maximum rate): visible in a Fig. 3-like "
            f"plot, as the paper says. Read in deg/s^2 instead it would give {yaw_model.flipper.m_off / yaw_model.body.c1:.4f} deg/s, "
            "invisible; the paper gives no unit."
        ),
        if_differs="the offset is not small or has the wrong sign",
        details={"offset_rate_deg_s": off, "m_off_n_m": yaw_model.flipper.m_off, "c1": yaw_model.body.c1},
        sensitivity=[
            sensitivity(
                INERTIA.name,
                INERTIA.alternatives[0],
                agrees=-0.15 <= deg_reading / ymax <= 0.0,
                our_value=deg_reading / ymax,
                note="offset rate / maximum rate; in range but invisible in a Fig. 3-like plot",
            )
        ],
    )


# ---------------------------------------------------------------------------------------------
# torque limit and delay (roll, section V-E)


@CLAIMS.add(
    "aqua.roll.saturation_delays",
    tags=("quick",),
    calibrated=ROLL_PRESET,
    assumptions=(TEXT_READING, SURFACE_ANGLE, ROLL_RATE),
)
def roll_saturation_delays(ctx: Context) -> Claim:
    """A lower torque limit delays the modelled roll response."""
    roll = PRESETS["roll"]
    lower = roll.replace(**{"flipper.t_sat": 0.9 * roll.flipper.t_sat})
    t50 = []
    for m in (roll, lower):
        sr = step_responses(m, [100.0], keep_records=True)[0]
        assert sr.rate is not None and sr.t is not None
        t50.append(float(np.interp(0.5, sr.rate / sr.steady_rate, sr.t)))
    return compare_exact(
        "aqua.roll.saturation_delays",
        paper=PAPER,
        where="section V-E",
        claim="an overestimated torque saturation (a lower T_sat) delays the modelled response",
        paper_value=True,
        our_value=bool(t50[1] > t50[0]),
        note=CONS + f"lowering roll T_sat by 10 % moves the time to half the steady rate from {1000 * t50[0]:.0f} to "
        f"{1000 * t50[1]:.0f} ms at 100 % (and caps the steady rate below 100 %).",
        if_differs="a lower torque limit does not delay the response",
        details={"t_half_ms": [1000 * t50[0], 1000 * t50[1]]},
    )


# ---------------------------------------------------------------------------------------------
# section V: fit quality on synthetic data


@CLAIMS.material
def fit_figure(ctx: Context) -> None:
    """The +-100 % pitch fit: tuning and validation logs against the fitted model."""
    f100 = _pitch_fits(ctx)[100.0]
    try:
        fig = plot_fit(f100, title="pitch +-100 %: synthetic tuning and validation logs, fitted model")
    except ImportError:  # pragma: no cover - matplotlib missing
        return
    ctx.add_figure(
        fig,
        "aqua_fit_pitch_100",
        "Section V check: model fitted to a synthetic +-100 % pitch log (tuning) and predicting another (validation)",
    )


def _tuning_error(ctx: Context, level: float) -> Claim:
    f = _pitch_fits(ctx)[level]
    es = f.summary("estimation")
    dur = _duration(ctx)
    return compare_range(
        f"aqua.fit.pitch{level:.0f}_tuning_error",
        paper=PAPER,
        where="section V-E, Fig. 5-6",
        claim=f"pitch +-{level:.0f} %: match within 3 deg (< 5 % of the test range) on the tuning sequence",
        paper_value="< 3 deg, < 5 %",
        our_value=es["max_error_deg"],
        unit="deg",
        low=0.0,
        high=3.0,
        why_tolerance="the paper's bound",
        note=CONS
        + f"synthetic {dur:g} s log of the pitch preset with IMU noise (0.3 deg white, 1 deg bias, 100 Hz), fitted "
        f"from a start 25 % off in every gain: max error {es['max_error_deg']:.2f} deg = {es['max_error_pct_of_range']:.1f} % "
        f"of the range, fit {es['fit_pct_mean']:.1f} %. The model is exact here, so this checks the identification, not "
        "the paper's model against the real robot.",
        if_differs="the fit does not reach the paper's accuracy even on data from the model itself",
        details={
            "estimation": es,
            "estimates": {e.name: e.to_dict() for e in f.estimates if e.free},
            "warnings": list(f.warnings),
        },
    )


def _validation_error(ctx: Context, level: float) -> Claim:
    vs = _pitch_fits(ctx)[level].summary("validation")
    return compare_range(
        f"aqua.fit.pitch{level:.0f}_validation_error",
        paper=PAPER,
        where="section V-E, Fig. 5-6",
        claim=f"pitch +-{level:.0f} %: less than 8 deg on the validation case",
        paper_value="< 8 deg",
        our_value=vs["max_error_deg"],
        unit="deg",
        low=0.0,
        high=8.0,
        why_tolerance="the paper's bound",
        note=CONS + f"a second synthetic log (other seed) predicted with the fitted parameters: max error "
        f"{vs['max_error_deg']:.2f} deg, fit {vs['fit_pct_mean']:.1f} %.",
        if_differs="the fitted model does not predict the validation log",
        details={"validation": vs},
    )


@CLAIMS.add(
    "aqua.fit.pitch100_tuning_error",
    tags=("fit",),
    basis="illustration",
    inputs=("eq. 1-7 model structure", PAPER_FILTER),
    calibrated=PITCH_PRESET,
    assumptions=(SYNTHETIC,),
)
def fit_pitch100_tuning_error(ctx: Context) -> Claim:
    """Section V-E: within 3 deg on the +-100 % tuning log."""
    return _tuning_error(ctx, 100.0)


@CLAIMS.add(
    "aqua.fit.pitch100_validation_error",
    tags=("fit",),
    basis="illustration",
    inputs=("eq. 1-7 model structure", PAPER_FILTER),
    calibrated=PITCH_PRESET,
    assumptions=(SYNTHETIC,),
)
def fit_pitch100_validation_error(ctx: Context) -> Claim:
    """Section V-E: within 8 deg on a +-100 % validation log."""
    return _validation_error(ctx, 100.0)


@CLAIMS.add(
    "aqua.fit.pitch50_tuning_error",
    tags=("fit",),
    basis="illustration",
    inputs=("eq. 1-7 model structure", PAPER_FILTER),
    calibrated=PITCH_PRESET,
    assumptions=(SYNTHETIC,),
)
def fit_pitch50_tuning_error(ctx: Context) -> Claim:
    """Section V-E: within 3 deg on the +-50 % tuning log."""
    return _tuning_error(ctx, 50.0)


@CLAIMS.add(
    "aqua.fit.pitch50_validation_error",
    tags=("fit",),
    basis="illustration",
    inputs=("eq. 1-7 model structure", PAPER_FILTER),
    calibrated=PITCH_PRESET,
    assumptions=(SYNTHETIC,),
)
def fit_pitch50_validation_error(ctx: Context) -> Claim:
    """Section V-E: within 8 deg on a +-50 % validation log."""
    return _validation_error(ctx, 50.0)


# ---------------------------------------------------------------------------------------------
# damping at 50 % (section V-E) and quadratic damping (section VI)


def _quadratic_fit_100(ctx: Context) -> FitResult:
    """The paper's linear model fitted to the quadratic-damping robot's 100 % log."""

    def compute() -> FitResult:
        ctx.step("aqua: damping at 50 % with a quadratic-damping robot")
        q100, _ = _quadratic_logs(ctx)
        return fit(q100, PRESETS["pitch"])

    return ctx.memo("aqua:fit:pitch-quadratic-100", compute)


@CLAIMS.add(
    "aqua.pitch.damping_50pct",
    tags=("fit",),
    basis="illustration",
    calibrated=QUAD_PRESET,
    assumptions=(SYNTHETIC, QUADRATIC),
)
def pitch_damping_50pct(ctx: Context) -> Claim:
    """Refitting the linear damping at 50 % on a quadratic-damping robot lowers it by about 30 %."""
    q100, q50 = _quadratic_logs(ctx)
    f_q100 = _quadratic_fit_100(ctx)
    f_q50 = fit(q50, f_q100.model, free=("c1",))
    red = 100.0 * (1.0 - f_q50.model.body.c1 / f_q100.model.body.c1)
    # the same two fits with the other Jacobian (0.8-1.5 s on one busy core): where the mis-specified fit stops
    # moves the verdict (21.8 % against 24.1 % in the full run), so the note says so
    s_q100 = fit(q100, PRESETS["pitch"], jacobian="sensitivities")
    s_q50 = fit(q50, s_q100.model, free=("c1",), jacobian="sensitivities")
    red_s = 100.0 * (1.0 - s_q50.model.body.c1 / s_q100.model.body.c1)
    paper_pct, band = 30.0, 7.5
    inside_s = abs(red_s - paper_pct) <= band
    fragile = (  # in the note (kept on success) and in the explanation (shown when it differs)
        "The verdict is fragile: the linear model is mis-specified for this robot, and where its 100 % fit stops in "
        f"the flat valley that leaves moves C. With the finite-difference Jacobian (fit's default, the value above) C "
        f"drops by {red:.1f} % (the 100 % fit's SSR {f_q100.ssr:.1f} deg^2); with the sensitivity Jacobian "
        f"(fit(..., jacobian='sensitivities'), the same logs and start) by {red_s:.1f} % (SSR {s_q100.ssr:.1f} deg^2), "
        f"{'inside' if inside_s else 'outside'} the +-{band:g} band. The verdict is the default fit's."
    )
    ch = _characterization(ctx, "pitch-quadratic")
    ss_ratio = math.degrees(ch.response(50.0).steady_rate) / math.degrees(ch.response(100.0).steady_rate)
    return compare_number(
        "aqua.pitch.damping_50pct",
        paper=PAPER,
        where="section V-E",
        claim="for the 50 % case the (linear) damping had to be reduced by about 30 %",
        paper_value=paper_pct,
        our_value=red,
        unit="%",
        abs=band,
        why_tolerance="'about 30 %': +-7.5 percentage points",
        note=CONS
        + f"a robot with purely quadratic damping (preset 'pitch-quadratic', same calibration targets) fitted with the "
        f"paper's linear model at 100 %, then with only C refitted at 50 %: C drops by {red:.1f} %. The steady-state argument "
        f"gives 1 - 1/sqrt(2) = 29.3 %. The price: its steady rate at 50 % is {ss_ratio:.3f} of the 100 % rate (sqrt law), "
        "not the 0.5 of a linear Fig. 3; the paper's 30 % damping change with K1 unchanged implies the same 0.71 ratio, "
        "a tension with Fig. 3's 'fairly linear' pitch rates that the text leaves open. " + fragile,
        if_differs=lambda: f"refitting C at 50 % changed it by {red:.1f} %, not ~30 %. " + fragile,
        details={
            "c1_fit_100": f_q100.model.body.c1,
            "c1_fit_50": f_q50.model.body.c1,
            "steady_rate_ratio_50_100": ss_ratio,
            "reduction_pct_sensitivity_jacobian": red_s,
            "c1_fit_100_sensitivity_jacobian": s_q100.model.body.c1,
            "c1_fit_50_sensitivity_jacobian": s_q50.model.body.c1,
        },
    )


@CLAIMS.add(
    "aqua.pitch.quadratic_one_set",
    tags=("fit",),
    basis="illustration",
    calibrated=QUAD_PRESET,
    assumptions=(SYNTHETIC, QUADRATIC),
)
def pitch_quadratic_one_set(ctx: Context) -> Claim:
    """Linear plus quadratic damping, one parameter set over both levels, beats the linear model on such a robot."""
    q100, q50 = _quadratic_logs(ctx)
    quad = PRESETS["pitch-quadratic"]
    both = q100 + q50
    val_both = [_exp(quad, 13, [50.0, 100.0], _duration(ctx), _HOLD, kind="levels")]
    comp: DampingComparison = compare_damping(both, PRESETS["pitch"], validate=val_both)
    rows = comp.rows()
    ctx.add_table(
        "pitch-quadratic robot, 100 % and 50 % logs fitted jointly: linear vs linear+quadratic damping",
        list(rows[0].keys()),
        [list(x.values()) for x in rows],
    )
    lin_v = comp.linear.summary("validation")["max_error_deg"]
    quad_v = comp.quadratic.summary("validation")["max_error_deg"]
    return compare_exact(
        "aqua.pitch.quadratic_one_set",
        paper=PAPER,
        where="section VI",
        claim="a mixture of squared and proportional damping gives a closer match across body rates (one parameter set)",
        paper_value=True,
        our_value=bool(comp.preferred()["bic"] == "linear+quadratic" and quad_v < lin_v),
        note=CONS
        + f"on the quadratic-damping robot's 100 % and 50 % logs fitted together, the linear+quadratic model is "
        f"preferred by BIC (delta BIC {comp.quadratic.bic - comp.linear.bic:.0f}) and predicts a mixed 50/100 % validation log "
        f"with max error {quad_v:.2f} deg against {lin_v:.2f} deg for the linear model. This illustrates the paper's "
        "suggestion; it is not evidence about the real robot's damping.",
        if_differs="the linear+quadratic model is not better on data with quadratic damping",
        details={
            "rows": rows,
            "preferred": comp.preferred(),
            "delta_aic": comp.quadratic.aic - comp.linear.aic,
            "delta_bic": comp.quadratic.bic - comp.linear.bic,
        },
    )


# ---------------------------------------------------------------------------------------------
# the 25 % adjustment (section V-E)


@CLAIMS.material
def adjustment_25_table(ctx: Context) -> None:
    """The pitch preset at 25 % against the paper's 25 % adjustment."""
    p_ch, a_ch = _adjusted_25(ctx)
    ctx.add_table(
        "pitch at 25 %: one parameter set against the paper's 25 % adjustment (K1 -15 %, K2 -50 %)",
        ["model", "steady rate deg/s", "response time ms", "overshoot %"],
        [
            ["pitch preset", math.degrees(p_ch.steady_rate), 1000 * p_ch.response_time, p_ch.overshoot_pct],
            ["K1 x 0.85, K2 x 0.5", math.degrees(a_ch.steady_rate), 1000 * a_ch.response_time, a_ch.overshoot_pct],
        ],
    )


@CLAIMS.add(
    "aqua.pitch.adjust_25pct_dead_band",
    tags=("fit", "slow"),
    basis="illustration",
    inputs=("the 25 % adjustment: K1 -15 %, K2 -50 % (section V-E)",),
    calibrated=PITCH_PRESET
    + (
        Calibrated(
            "dead band of the synthetic robot, chosen so that the refitted K1 drops by 14.5 %",
            ("aqua.pitch.adjust_25pct_dead_band",),
            "section V-E (K1 decreased by 15 % for the 25 % case)",
            "aquarom.aqua.reproduce.pitch_adjust_25pct_dead_band",
        ),
    ),
    assumptions=(SYNTHETIC,),
)
def pitch_adjust_25pct_dead_band(ctx: Context) -> Claim:
    """The paper's dead-band explanation of its 25 % adjustment, tested on a robot with a dead band."""
    ctx.step("aqua: testing the dead-band explanation of the 25 % case")
    pitch = PRESETS["pitch"]
    dur = _duration(ctx)
    p_ch, a_ch = _adjusted_25(ctx)
    cache: dict[float, tuple[float, float, float]] = {}

    def band_ratios(band: float) -> tuple[float, float, float]:
        key = round(band, 12)
        if key not in cache:
            truth = pitch.replace(**{"flipper.dead_band": float(band)})
            f100_b = fit([_exp(truth, 41, 100.0, dur, _HOLD)], pitch)
            f25_b = fit([_exp(truth, 42, 25.0, dur, _HOLD)], f100_b.model, free=("k1", "k2"))
            cache[key] = (
                f25_b.estimate("k1").value / f100_b.estimate("k1").value,
                f25_b.estimate("k2").value / f100_b.estimate("k2").value,
                f25_b.summary("estimation")["max_error_deg"],
            )
        return cache[key]

    band = float(
        cast(Any, brentq)(
            lambda b: band_ratios(b)[0] - 0.85,
            math.radians(0.25),
            math.radians(1.5),
            xtol=math.radians(0.05 if ctx.quick else 0.01),
        )
    )
    k1_ratio, k2_ratio, err25 = band_ratios(band)
    t_exit = -PAPER_TAU * math.log(1.0 - band / (0.25 * pitch.surface_angle_max))
    return compare_number(
        "aqua.pitch.adjust_25pct_dead_band",
        paper=PAPER,
        where="section V-E",
        claim="for the 25 % case K1 had to be decreased by 15 % and K2 by 50 %, possibly a dead band of the flexible surface",
        paper_value=50.0,
        our_value=100.0 * (1.0 - k2_ratio),
        unit="% decrease of K2",
        abs=10.0,
        why_tolerance="+-10 percentage points around the paper's 50 %",
        note=CONS + "a robot with a surface dead band fitted as the paper did (all gains at 100 %, then K1 and K2 "
        f"refitted at 25 %) needs K2 -{100 * (1 - k2_ratio):.0f} % when K1 -15 %.",
        if_differs=(
            CONS + f"a dead band of {math.degrees(band):.2f} deg (chosen so that the refitted K1 drops by "
            f"{100 * (1 - k1_ratio):.1f} %, as in the paper) makes the refitted K2 drop by only {100 * (1 - k2_ratio):.0f} %: "
            "the dead band costs the transient term about as much as the static one (the filtered 25 % command "
            f"leaves the band {1000 * t_exit:.0f} ms after a step). The paper's K2 -50 % needs another mechanism (a transient lift that "
            "weakens at small deflections, for instance); with the paper's adjustment applied to our preset the 25 % "
            f"response time changes from {1000 * p_ch.response_time:.0f} to {1000 * a_ch.response_time:.0f} ms."
        ),
        details={
            "dead_band_deg": math.degrees(band),
            "k1_ratio": k1_ratio,
            "k2_ratio": k2_ratio,
            "max_error_25pct_deg": err25,
            "evaluations": {f"{math.degrees(k):.4f}": v for k, v in cache.items()},
        },
    )


@CLAIMS.material
def conventions_notes(ctx: Context) -> None:
    """The conventions and assumptions behind every claim."""
    for text in (
        "Conventions: positive pitch = nose up, positive roll = starboard down, positive yaw = nose to starboard. "
        "The transient term is taken sign-preserving (K2 theta_dot|theta_dot|): theta_dot^2 literally would push the "
        "same way for both directions of flipper motion, so -u would not mirror +u (see FlipperMoment).",
        "T_sat is read as a limit on the flipper motor (moment feedback, Fig. 4): the surface angle lags the filtered "
        "command whenever the moment would exceed T_sat. With a large K2 this sustains the moment at T_sat while the "
        "surface creeps to its target, which gives the long overshoot plateaus of the 50-75 % step responses.",
        f"Fixed as in the paper: tau = {PAPER_TAU} s, T = {PAPER_PERIOD} s. Assumed (not in the paper): I = 1 kg m^2 "
        "(scale invariance), 30 deg surface angle at 100 % command, +-30 deg yaw amplitude change, K2 = 0 for yaw.",
    ):
        ctx.add_note(text)
