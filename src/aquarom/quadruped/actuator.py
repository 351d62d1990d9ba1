"""Joint actuators: motor data tables, gearbox sizing from torque and speed
requirements, and planetary stage checks (paper section 4.3, Tables 4-5).

The paper's sizing (section 4.3): a BlueRobotics brushless motor (Table 4:
1120 rpm at 10 W, 20 V) behind three planetary stages of 1/6 gives
omega_gb = 1120 rpm / 6^3 = 5.185 rpm >= omega_2 = 4.32 rpm and, from the power,
T_gb = P / omega_gb = 18.4 N m >= T_Q2 = 16.02 N m. We follow that "rated
point" model -- the motor delivers its rated power at its rated speed, the
gearbox trades speed for torque -- with an explicit efficiency (the paper uses
none, i.e. efficiency 1).

Units: SI inside (rad/s, N m, W); rpm only in names ending ``_rpm``, PWM pulse
widths in microseconds in names ending ``_us``.
"""

from __future__ import annotations

import functools
import json
import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..contract import check_array, check_number
from ..dataio import Column, TableSchema, describe_file
from ..errors import DataFormatError, ParameterError, PhysicalLimitWarning
from ..params import Params, PresetRegistry, param

__all__ = [
    "RPM",
    "MOTOR_TABLE_SCHEMA",
    "MotorTable",
    "MotorParams",
    "MOTOR_PRESETS",
    "BLUEROBOTICS_TABLE4",  # noqa: F822 - a lazy module attribute (__getattr__ below)
    "bluerobotics_table4",
    "GearboxParams",
    "PAPER_GEARBOX",
    "JointRequirement",
    "GearboxSizing",
    "gearbox_output",
    "size_gearbox",
    "check_envelope",
    "motor_requirement",
    "catalogue_fit",
    "PlanetaryStage",
    "PAPER_PLANETARY",
    "check_planetary",
    "planetary_for_ratio",
    "REQUIREMENTS_SCHEMA",
    "REQUIREMENT_KEY_ALIASES",
    "load_requirements",
    "requirement_from_file",
    "requirement_of",
]

#: rad/s per rpm
RPM = 2.0 * math.pi / 60.0

MOTOR_TABLE_SCHEMA = TableSchema(
    name="motor data table",
    columns=(
        Column("pwm_us", "us", "ESC pulse width", ge=500.0, le=2500.0),
        Column("rpm", "rpm", "motor speed magnitude; the direction follows from pwm_us vs the neutral pulse", ge=0.0),
        Column("current_a", "A", "supply current", required=False, ge=0.0),
        Column("voltage_v", "V", "supply voltage", required=False, ge=0.0),
        Column("power_w", "W", "electrical power", required=False, ge=0.0),
        Column("force_kgf", "kgf", "thrust with the propeller (signed)", required=False),
        Column("efficiency_g_per_w", "g/W", "thrust efficiency", required=False, ge=0.0),
    ),
    time_column=None,
    min_rows=2,
)


@dataclass(frozen=True)
class MotorTable:
    """A motor's measured PWM-speed table.

    Attributes
    ----------
    pwm_us: pulse widths, increasing [us].
    speed: signed motor speed [rad/s] (negative below the neutral pulse).
    power: electrical power [W] (NaN where not given).
    source: where the table came from.
    neutral_us: the ESC's neutral (stop) pulse [us].
    """

    pwm_us: np.ndarray
    speed: np.ndarray
    power: np.ndarray
    source: str = ""
    neutral_us: float = 1500.0
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def rpm_signed(self) -> np.ndarray:
        """Signed speed [rpm]."""
        return self.speed / RPM

    @classmethod
    def load(cls, path: str | Path, *, neutral_us: float = 1500.0) -> MotorTable:
        """Read a CSV/Parquet table following :data:`MOTOR_TABLE_SCHEMA`."""
        df = MOTOR_TABLE_SCHEMA.load(path)
        return cls.from_frame(df, source=str(path), neutral_us=neutral_us)

    @classmethod
    def from_frame(cls, df: Any, *, source: str = "<table>", neutral_us: float = 1500.0) -> MotorTable:
        """Build from a :class:`pandas.DataFrame` following :data:`MOTOR_TABLE_SCHEMA` (validated)."""
        df = MOTOR_TABLE_SCHEMA.validate(df, source=source).sort_values("pwm_us").reset_index(drop=True)
        pwm = df["pwm_us"].to_numpy(dtype=float)
        if np.any(np.diff(pwm) <= 0):
            i = int(np.nonzero(np.diff(pwm) <= 0)[0][0])
            raise DataFormatError(f"{source}: column 'pwm_us' has the value {pwm[i]:g} twice")
        rpm = df["rpm"].to_numpy(dtype=float)
        sign = np.sign(pwm - neutral_us)
        bad = (sign == 0) & (rpm != 0)
        if bad.any():
            raise DataFormatError(
                f"{source}: the neutral pulse {neutral_us:g} us has a nonzero speed {rpm[bad][0]:g} rpm"
            )
        power = df["power_w"].to_numpy(dtype=float) if "power_w" in df else np.full(pwm.size, np.nan)
        extra = {c: df[c].to_numpy(dtype=float) for c in df.columns if c not in ("pwm_us", "rpm", "power_w")}
        return cls(pwm_us=pwm, speed=sign * rpm * RPM, power=power, source=source, neutral_us=neutral_us, extra=extra)


def _packaged_table(name: str) -> MotorTable:
    ref = resources.files("aquarom.quadruped").joinpath("data", name)
    with resources.as_file(ref) as p:
        t = MotorTable.load(p)
    return MotorTable(t.pwm_us, t.speed, t.power, f"aquarom/quadruped/data/{name}", t.neutral_us, t.extra)


@dataclass(frozen=True)
class MotorParams(Params):
    """A speed-controlled motor behind an ESC (rated point and PWM window)."""

    rated_speed: float = param(1120.0 * RPM, unit="rad/s", gt=0, doc="rated (maximum tabulated) motor speed")
    rated_power: float = param(10.0, unit="W", gt=0, doc="power at the rated speed")
    voltage: float = param(20.0, unit="V", gt=0, doc="supply voltage")
    pwm_neutral_us: float = param(1500.0, unit="us", gt=0, doc="neutral (stop) pulse width")
    pwm_min_us: float = param(1100.0, unit="us", gt=0, doc="shortest pulse the ESC accepts (full reverse)")
    pwm_max_us: float = param(1900.0, unit="us", gt=0, doc="longest pulse the ESC accepts (full forward)")
    dead_band_us: float = param(25.0, unit="us", ge=0, doc="half-width of the ESC dead band around neutral")

    def __check_init__(self) -> None:
        if not self.pwm_min_us < self.pwm_neutral_us - self.dead_band_us:
            raise ParameterError(
                f"MotorParams: pwm_min_us = {self.pwm_min_us:g} must be below the dead band "
                f"[{self.pwm_neutral_us - self.dead_band_us:g}, {self.pwm_neutral_us + self.dead_band_us:g}] us"
            )
        if not self.pwm_max_us > self.pwm_neutral_us + self.dead_band_us:
            raise ParameterError(
                f"MotorParams: pwm_max_us = {self.pwm_max_us:g} must be above the dead band "
                f"[{self.pwm_neutral_us - self.dead_band_us:g}, {self.pwm_neutral_us + self.dead_band_us:g}] us"
            )

    @property
    def rated_torque(self) -> float:
        """P / omega at the rated point [N m]."""
        return self.rated_power / self.rated_speed

    def check_speed(self, speed: ArrayLike, what: str = "motor speed") -> None:
        """Raise :class:`ParameterError` if any |speed| [rad/s] exceeds the rated speed."""
        s = np.abs(check_array(what, speed, "rad/s"))
        if s.size and float(s.max()) > self.rated_speed * (1 + 1e-12):
            raise ParameterError(
                f"{what} {float(s.max()) / RPM:.6g} rpm is beyond the motor's rated {self.rated_speed / RPM:.6g} rpm"
            )

    def check_pwm(self, pwm_us: ArrayLike, what: str = "PWM") -> None:
        """Raise :class:`ParameterError` if any pulse is outside the ESC's [pwm_min_us, pwm_max_us]."""
        p = check_array(what, pwm_us, "us")
        eps = 1e-9  # round-off at the window's ends
        if p.size and (float(p.min()) < self.pwm_min_us - eps or float(p.max()) > self.pwm_max_us + eps):
            bad = float(p.min()) if float(p.min()) < self.pwm_min_us else float(p.max())
            raise ParameterError(
                f"{what} = {bad:.6g} us is outside the ESC's range [{self.pwm_min_us:g}, {self.pwm_max_us:g}] us"
            )

    @classmethod
    def from_table(cls, table: MotorTable, **kw: Any) -> MotorParams:
        """Rated point from a table: the largest |speed| and the largest power."""
        i = int(np.argmax(np.abs(table.speed)))
        if "rated_power" not in kw:
            if not np.any(np.isfinite(table.power)):
                raise ParameterError(f"{table.source}: the table has no power_w column; pass rated_power")
            kw["rated_power"] = float(np.nanmax(table.power))
        return cls(rated_speed=float(abs(table.speed[i])), pwm_neutral_us=table.neutral_us, **kw)


@functools.cache
def bluerobotics_table4() -> MotorTable:
    """The paper's Table 4 (packaged file ``data/bluerobotics_table4.csv``), loaded on first use."""
    return _packaged_table("bluerobotics_table4.csv")


def __getattr__(name: str) -> Any:  # lazy module attribute (PEP 562): reading the file needs pandas
    if name == "BLUEROBOTICS_TABLE4":
        return bluerobotics_table4()
    raise AttributeError(name)


MOTOR_PRESETS: PresetRegistry[MotorParams] = PresetRegistry("motor")
MOTOR_PRESETS.register(
    "bluerobotics-table4",
    # the rated point of Table 4 (1120 rpm, 10 W); equal to MotorParams.from_table(bluerobotics_table4())
    MotorParams(rated_speed=1120.0 * RPM, rated_power=10.0),
    source="Pérez Bayas et al., Table 4 (BlueRobotics brushless motor at 20 V): 1120 rpm, 10 W; "
    "ESC window 1100-1900 us and 1500 us neutral (BlueRobotics Basic ESC); dead band +-25 us (our assumption, "
    "the paper gives none)",
    description="data file: aquarom/quadruped/data/bluerobotics_table4.csv",
)


@dataclass(frozen=True)
class GearboxParams(Params):
    """A gearbox of identical stages."""

    stage_ratio: float = param(6.0, unit="-", gt=1, doc="speed reduction of one stage (input / output)")
    stages: int = param(3, unit="-", ge=1, integer=True, doc="number of stages")
    efficiency_per_stage: float = param(1.0, unit="-", gt=0, le=1, doc="power efficiency of one stage (paper: 1)")

    @property
    def ratio(self) -> float:
        """Total reduction stage_ratio ** stages [-]."""
        return self.stage_ratio**self.stages

    @property
    def efficiency(self) -> float:
        """Total efficiency [-]."""
        return self.efficiency_per_stage**self.stages


PAPER_GEARBOX = GearboxParams()


def gearbox_output(motor: MotorParams, gearbox: GearboxParams) -> dict[str, float]:
    """Output speed omega_m / i [rad/s] and torque eta P / omega_out [N m] at the rated point."""
    w = motor.rated_speed / gearbox.ratio
    return {
        "speed": w,
        "speed_rpm": w / RPM,
        "torque": gearbox.efficiency * motor.rated_power / w,
        "ratio": gearbox.ratio,
    }


@dataclass(frozen=True)
class JointRequirement:
    """What a joint needs (from a gait cycle or design values).

    Attributes: ``peak_torque`` [N m], ``peak_speed`` [rad/s], ``rms_torque``
    [N m], ``peak_power`` max |tau omega| [W] (NaN when only peaks are known).
    """

    peak_torque: float
    peak_speed: float
    rms_torque: float = math.nan
    peak_power: float = math.nan

    def __post_init__(self) -> None:
        for k in ("peak_torque", "peak_speed"):
            v = getattr(self, k)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"JointRequirement.{k} = {v!r} must be a finite number >= 0")

    @classmethod
    def from_cycle(cls, torque: ArrayLike, speed: ArrayLike) -> JointRequirement:
        """From torque [N m] and speed [rad/s] samples over a gait cycle (same length)."""
        tau = np.asarray(torque, dtype=float)
        w = np.asarray(speed, dtype=float)
        if tau.shape != w.shape or tau.ndim != 1 or tau.size < 2:
            raise ParameterError(f"torque and speed must be 1-D of equal length >= 2, got {tau.shape} and {w.shape}")
        if not (np.all(np.isfinite(tau)) and np.all(np.isfinite(w))):
            raise ParameterError("torque or speed contains NaN or inf")
        return cls(
            float(np.max(np.abs(tau))),
            float(np.max(np.abs(w))),
            float(np.sqrt(np.mean(tau**2))),
            float(np.max(np.abs(tau * w))),
        )

    def to_dict(self) -> dict[str, float]:
        """The four numbers by name (SI)."""
        return {
            "peak_torque": self.peak_torque,
            "peak_speed": self.peak_speed,
            "rms_torque": self.rms_torque,
            "peak_power": self.peak_power,
        }


@dataclass(frozen=True)
class GearboxSizing:
    """Result of :func:`size_gearbox`.

    Attributes
    ----------
    gearbox: the chosen gearbox (or the closest one when infeasible).
    output_speed, output_torque: at the motor's rated point [rad/s], [N m].
    speed_margin, torque_margin: output / required [-] (>= 1 when met).
    ratio_window: (lowest, highest) total ratio meeting torque and speed [-]
        (lowest > highest when no ratio can: the motor's power is too small).
    feasible: both requirements met.
    candidates: per number of stages, (stages, ratio, speed, torque, ok).
    """

    gearbox: GearboxParams
    requirement: JointRequirement
    output_speed: float
    output_torque: float
    speed_margin: float
    torque_margin: float
    ratio_window: tuple[float, float]
    feasible: bool
    candidates: list[tuple[int, float, float, float, bool]]
    basis: str

    @property
    def output_speed_rpm(self) -> float:
        """Output speed [rpm]."""
        return self.output_speed / RPM

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready: the chosen box, its output, margins and every candidate."""
        return {
            "stages": self.gearbox.stages,
            "stage_ratio": self.gearbox.stage_ratio,
            "ratio": self.gearbox.ratio,
            "efficiency": self.gearbox.efficiency,
            "output_speed_rad_s": self.output_speed,
            "output_speed_rpm": self.output_speed_rpm,
            "output_torque_n_m": self.output_torque,
            "speed_margin": self.speed_margin,
            "torque_margin": self.torque_margin,
            "ratio_window": list(self.ratio_window),
            "feasible": self.feasible,
            "basis": self.basis,
            "requirement": self.requirement.to_dict(),
            "candidates": [
                {"stages": s, "ratio": r, "speed_rpm": w / RPM, "torque_n_m": t, "ok": ok}
                for s, r, w, t, ok in self.candidates
            ],
        }


#: schema name of a joint requirements file (written by
#: :meth:`aquarom.quadruped.multibody.Envelope.to_json`, read by ``aquarom quadruped actuator size --requirements``)
REQUIREMENTS_SCHEMA = "aquarom.quadruped.requirements/1"


#: old spellings of the requirements file's keys (before the one unit-suffix rule, aquarom 0.2.0) -> the
#: canonical ones; :func:`load_requirements` accepts either (both: they must agree).
REQUIREMENT_KEY_ALIASES: dict[str, str] = {
    "torque_N_m": "torque_n_m",
    "rms_torque_N_m": "rms_torque_n_m",
    "peak_torque_N_m": "peak_torque_n_m",
    "power_W": "power_w",
    "peak_power_W": "peak_power_w",
}


def _canonical_keys(block: Any, where: str, path: Path) -> Any:
    """``block`` with the canonical key added beside each old spelling (both given: they must agree)."""
    if not isinstance(block, dict):
        return block
    out = dict(block)
    for old, new in REQUIREMENT_KEY_ALIASES.items():
        if old in block:
            if new in block and block[new] != block[old]:
                raise DataFormatError(
                    f"{path}: {where}.{new} = {block[new]!r} and its old spelling {where}.{old} = "
                    f"{block[old]!r} disagree"
                )
            out.setdefault(new, block[old])
    return out


def load_requirements(path: str | Path) -> dict[str, Any]:
    """Read a joint requirements JSON file and check it.

    Format ``aquarom.quadruped.requirements/1``: a ``design`` block with
    ``torque_n_m`` [N m], ``speed_rad_s`` [rad/s], ``speed_rpm`` [rpm],
    ``rms_torque_n_m`` [N m] and ``power_w`` [W], and a ``joints`` table with the
    same quantities per joint (``peak_torque_n_m``, ``peak_power_w``, ...). Files
    written before aquarom 0.2.0 spell the suffixes ``_N_m`` and ``_W``
    (:data:`REQUIREMENT_KEY_ALIASES`); they are read too, and the returned document
    has the canonical keys added. Raises :class:`DataFormatError` naming the file.
    """
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except (OSError, ValueError) as exc:
        raise DataFormatError(
            f"{p} is {describe_file(p)}, not a requirements JSON file (schema {REQUIREMENTS_SCHEMA!r}, written by "
            f"'aquarom quadruped simulate --envelope'): {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        ) from None
    if not isinstance(doc, dict) or doc.get("schema") != REQUIREMENTS_SCHEMA:
        got = doc.get("schema") if isinstance(doc, dict) else type(doc).__name__
        raise DataFormatError(f"{p}: not a requirements file (schema {REQUIREMENTS_SCHEMA!r} expected, got {got!r})")
    doc["design"] = _canonical_keys(doc.get("design", {}), "design", p)
    if isinstance(doc.get("joints"), dict):
        doc["joints"] = {k: _canonical_keys(v, f"joints.{k}", p) for k, v in doc["joints"].items()}
    for k in ("torque_n_m", "speed_rad_s"):
        v = doc["design"].get(k) if isinstance(doc["design"], dict) else None
        if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise DataFormatError(f"{p}: design.{k} = {v!r} must be a finite number >= 0")
    _warn_bearing(doc.get("bearing"), p)
    return doc


def _warn_bearing(bearing: Any, path: Path) -> None:
    """Warn when the requirements come from a run whose feet exceeded the soil's bearing limit."""
    if not isinstance(bearing, dict):
        return
    ratio = bearing.get("ratio_max")
    if isinstance(ratio, (int, float)) and ratio > 1:
        foot = bearing.get("foot", "?")
        peak = (bearing.get("peak_load_n") or {}).get(foot, float("nan"))
        warnings.warn(
            f"{path}: these requirements come from a run whose foot {foot} loaded soil {bearing.get('soil', '?')!r} "
            f"with {peak:.4g} N, {ratio:.2f} x its bearing limit F_limit = {bearing.get('bearing_limit_n', float('nan')):.4g} N: "
            "the torques assume a soil that holds the feet",
            PhysicalLimitWarning,
            stacklevel=3,
        )


def requirement_from_file(path: str | Path) -> JointRequirement:
    """The design-point :class:`JointRequirement` of a requirements file (see :func:`load_requirements`)."""
    return requirement_of(load_requirements(path)["design"])


def requirement_of(d: Mapping[str, Any]) -> JointRequirement:
    """The :class:`JointRequirement` of a requirements file's ``design`` block, as :func:`load_requirements` returns it.

    Parameters
    ----------
    d:
        The block: ``torque_n_m`` [N m], ``speed_rad_s`` [rad/s], optionally ``rms_torque_n_m`` [N m] and
        ``power_w`` [W].
    """
    return JointRequirement(
        float(d["torque_n_m"]),
        float(d["speed_rad_s"]),
        float(d.get("rms_torque_n_m", math.nan)),
        float(d.get("power_w", math.nan)),
    )


def size_gearbox(
    requirement: JointRequirement,
    motor: MotorParams,
    *,
    stage_ratio: float = 6.0,
    efficiency_per_stage: float = 1.0,
    max_stages: int = 6,
    basis: str = "peak",
) -> GearboxSizing:
    """Choose the number of identical stages so the joint gets its torque and speed.

    The output speed omega_m / i must reach the required speed and the torque
    eta P i / omega_m the required torque (``basis="peak"``: peak torque;
    ``"rms"``: RMS torque over the cycle, the thermal view). Among the feasible
    stage counts the one with the largest smaller margin is chosen.

    Parameters
    ----------
    requirement:
        What the joint needs (torque [N m], speed [rad/s]).
    motor:
        The motor (rated power [W] and speed [rad/s]).
    stage_ratio:
        Reduction ratio of one stage [-] (> 1).
    efficiency_per_stage:
        Efficiency of one stage [-], in (0, 1].
    max_stages:
        Most stages to consider [-].
    basis:
        ``"peak"`` or ``"rms"``: which torque requirement must be met.
    """
    stage_ratio = check_number("stage_ratio", stage_ratio, gt=1)
    efficiency_per_stage = check_number("efficiency_per_stage", efficiency_per_stage, gt=0, le=1)
    if isinstance(max_stages, bool) or not isinstance(max_stages, (int, np.integer)) or not 1 <= max_stages <= 64:
        raise ParameterError(f"max_stages = {max_stages!r} is not valid: must be a whole number in [1, 64]")
    if basis not in ("peak", "rms"):
        raise ParameterError(f"basis = {basis!r} must be 'peak' or 'rms'")
    treq = requirement.peak_torque if basis == "peak" else requirement.rms_torque
    if not math.isfinite(treq):
        raise ParameterError("basis 'rms' needs a requirement from a cycle (JointRequirement.from_cycle)")
    wreq = requirement.peak_speed
    if not (isinstance(max_stages, (int, np.integer)) and max_stages >= 1):
        raise ParameterError(f"max_stages = {max_stages!r} must be an integer >= 1")
    GearboxParams(stage_ratio=stage_ratio, stages=1, efficiency_per_stage=efficiency_per_stage)  # validates
    cands = []
    for n in range(1, int(max_stages) + 1):
        g = GearboxParams(stage_ratio=stage_ratio, stages=n, efficiency_per_stage=efficiency_per_stage)
        o = gearbox_output(motor, g)
        ok = o["speed"] >= wreq and o["torque"] >= treq
        cands.append((n, g.ratio, o["speed"], o["torque"], ok))
    eta_mid = efficiency_per_stage**3  # for the window (depends weakly on the stage count)
    lo = treq * motor.rated_speed / (eta_mid * motor.rated_power) if treq > 0 else 1.0
    hi = motor.rated_speed / wreq if wreq > 0 else math.inf

    def score(c: tuple[int, float, float, float, bool]) -> float:
        _, _, w, t, _ = c
        return min(w / wreq if wreq > 0 else math.inf, t / treq if treq > 0 else math.inf)

    feas = [c for c in cands if c[4]]
    best = max(feas, key=score) if feas else max(cands, key=score)
    g = GearboxParams(stage_ratio=stage_ratio, stages=best[0], efficiency_per_stage=efficiency_per_stage)
    return GearboxSizing(
        gearbox=g,
        requirement=requirement,
        output_speed=best[2],
        output_torque=best[3],
        speed_margin=best[2] / wreq if wreq > 0 else math.inf,
        torque_margin=best[3] / treq if treq > 0 else math.inf,
        ratio_window=(lo, hi),
        feasible=bool(best[4]),
        candidates=cands,
        basis=basis,
    )


def check_envelope(torque: ArrayLike, speed: ArrayLike, motor: MotorParams, gearbox: GearboxParams) -> dict[str, Any]:
    """Check a joint's history of ``torque`` [N m] and ``speed`` [rad/s] against the geared motor.

    The rated-point model gives a rectangle |omega| <= omega_m / i, |tau| <= eta P i / omega_m;
    returns the fraction of samples inside, the worst speed and torque ratios and
    the index of the worst sample.
    """
    tau = np.abs(check_array("torque", torque, "N m"))
    w = np.abs(check_array("speed", speed, "rad/s"))
    if tau.shape != w.shape:
        raise ParameterError(f"torque and speed have different shapes {tau.shape} and {w.shape}")
    o = gearbox_output(motor, gearbox)
    rs = w / o["speed"]
    rt = tau / o["torque"]
    worst = np.maximum(rs, rt)
    return {
        "inside_fraction": float(np.mean(worst <= 1.0)),
        "max_speed_ratio": float(rs.max()),
        "max_torque_ratio": float(rt.max()),
        "worst_index": int(np.argmax(worst)),
        "output_speed": o["speed"],
        "output_torque": o["torque"],
    }


def motor_requirement(requirement: JointRequirement, gearbox: GearboxParams) -> dict[str, float]:
    """What the motor behind ``gearbox`` must deliver for a joint ``requirement`` (the envelope at the motor).

    Through a reduction ``i`` of efficiency ``eta``: motor torque = joint torque / (i eta) [N m],
    motor speed = joint speed x i [rad/s], and the mechanical power at the motor
    ``rated_power_w = T_joint omega_joint / eta`` [W] (the peak torque and the peak speed together: the rated point a
    rated-point motor must reach, :func:`size_gearbox`'s model). RMS values are NaN when the
    requirement has none.

    Parameters
    ----------
    requirement:
        The joint's peak (and RMS) torque [N m] and peak speed [rad/s].
    gearbox:
        The gearbox between motor and joint (ratio and efficiency).
    """
    i, eta = gearbox.ratio, gearbox.efficiency
    w = requirement.peak_speed * i
    return {
        "ratio": i,
        "efficiency": eta,
        "peak_torque_n_m": requirement.peak_torque / (i * eta),
        "rms_torque_n_m": requirement.rms_torque / (i * eta),
        "peak_speed_rad_s": w,
        "peak_speed_rpm": w / RPM,
        "rated_power_w": requirement.peak_torque * requirement.peak_speed / eta,
    }


def catalogue_fit(
    requirement: JointRequirement,
    *,
    stage_ratio: float = 6.0,
    efficiency_per_stage: float = 1.0,
    max_stages: int = 6,
    basis: str = "peak",
    motors: PresetRegistry[MotorParams] | None = None,
) -> list[dict[str, Any]]:
    """Every catalogue motor (default :data:`MOTOR_PRESETS`) sized for ``requirement`` with :func:`size_gearbox`.

    One entry per motor: its name, rated power [W] and speed [rpm], whether some stage count meets the
    requirement (``feasible``), the chosen stages, ratio and margins, and ``power_ratio`` = the rated
    power over the power the requirement needs at the motor (below 1: no gearbox can make it).

    Parameters
    ----------
    requirement:
        The joint's torque [N m] and speed [rad/s].
    stage_ratio:
        Reduction of one stage [-].
    efficiency_per_stage:
        Efficiency of one stage [-].
    max_stages:
        Most stages to consider [-].
    basis:
        ``"peak"`` or ``"rms"`` torque.
    motors:
        The catalogue (default :data:`MOTOR_PRESETS`).
    """
    out = []
    for name, m in (motors or MOTOR_PRESETS).items():
        s = size_gearbox(
            requirement,
            m,
            stage_ratio=stage_ratio,
            efficiency_per_stage=efficiency_per_stage,
            max_stages=max_stages,
            basis=basis,
        )
        treq = requirement.peak_torque if basis == "peak" else requirement.rms_torque
        need = treq * requirement.peak_speed / s.gearbox.efficiency
        out.append(
            {
                "motor": name,
                "rated_power_w": m.rated_power,
                "rated_speed_rpm": m.rated_speed / RPM,
                "feasible": s.feasible,
                "stages": s.gearbox.stages,
                "ratio": s.gearbox.ratio,
                "speed_margin": s.speed_margin,
                "torque_margin": s.torque_margin,
                "power_ratio": m.rated_power / need if need > 0 else math.inf,
            }
        )
    return out


# -----------------------------------------------------------------------------
# planetary stage (Table 5)
# -----------------------------------------------------------------------------
@dataclass(frozen=True)
class PlanetaryStage(Params):
    """One planetary stage (tooth counts and pitch diameters, m)."""

    sun_teeth: int = param(12, unit="-", ge=4, integer=True, doc="teeth of the sun gear ('sprocket' in Table 5)")
    ring_teeth: int = param(36, unit="-", ge=8, integer=True, doc="teeth of the ring gear ('crown' in Table 5)")
    planet_teeth: int = param(
        0, unit="-", ge=0, integer=True, doc="teeth of each planet (0: from the coaxial condition)"
    )
    planets: int = param(3, unit="-", ge=1, integer=True, doc="number of planets")
    sun_pitch_diameter: float = param(0.024, unit="m", gt=0, doc="sun pitch diameter")
    ring_pitch_diameter: float = param(0.072, unit="m", gt=0, doc="ring pitch diameter")
    sun_whole_depth: float = param(9.2e-3, unit="m", gt=0, doc="whole depth of the sun's teeth (Table 5)")
    ring_whole_depth: float = param(7.58e-3, unit="m", gt=0, doc="whole depth of the ring's teeth (Table 5)")

    def __check_init__(self) -> None:
        if self.ring_teeth <= self.sun_teeth:
            raise ParameterError(
                f"PlanetaryStage: ring_teeth = {self.ring_teeth} must exceed sun_teeth = {self.sun_teeth}"
            )


PAPER_PLANETARY = PlanetaryStage()


def check_planetary(stage: PlanetaryStage = PAPER_PLANETARY, *, tol: float = 1e-6) -> dict[str, Any]:
    """Consistency of a planetary stage and its ratios in the three arrangements.

    Checks: one module for sun and ring (d = m Z); the coaxial condition
    Z_r = Z_s + 2 Z_p; equal spacing of the planets ((Z_s + Z_r) / N integer);
    planets fit side by side ((Z_p + 2) < (Z_s + Z_p) sin(pi / N)); the whole
    depth against the standard 2.25 m. Ratios (input/output): ring fixed, sun ->
    carrier: 1 + Z_r/Z_s; carrier fixed, sun -> ring: -Z_r/Z_s; sun fixed,
    ring -> carrier: 1 + Z_s/Z_r.

    Parameters
    ----------
    stage:
        The stage (tooth counts [-], pitch diameters and whole depths [m]).
    tol:
        Relative tolerance of the geometric checks [-].
    """
    tol = check_number("tol", tol, gt=0)
    zs, zr = stage.sun_teeth, stage.ring_teeth
    m_s = stage.sun_pitch_diameter / zs
    m_r = stage.ring_pitch_diameter / zr
    zp_coax = (zr - zs) / 2
    zp = stage.planet_teeth if stage.planet_teeth else zp_coax
    n = stage.planets
    module = 0.5 * (m_s + m_r)
    return {
        "module_sun": m_s,
        "module_ring": m_r,
        "module_consistent": abs(m_s - m_r) <= tol * max(m_s, m_r) + 1e-12,
        "planet_teeth": zp,
        "planet_teeth_from_coaxial": zp_coax,
        "coaxial_ok": float(zp) == float(zp_coax) and float(zp_coax).is_integer(),
        "equal_spacing_ok": ((zs + zr) % n) == 0,
        "planets_fit": (zp + 2) < (zs + zp) * math.sin(math.pi / n),
        "standard_whole_depth": 2.25 * module,
        "whole_depth_sun_over_standard": stage.sun_whole_depth / (2.25 * module),
        "whole_depth_ring_over_standard": stage.ring_whole_depth / (2.25 * module),
        "ratio_ring_fixed": 1.0 + zr / zs,
        "ratio_carrier_fixed": -zr / zs,
        "ratio_sun_fixed": 1.0 + zs / zr,
    }


def planetary_for_ratio(
    ratio: float, *, planets: int = 3, min_teeth: int = 12, max_sun: int = 40
) -> list[dict[str, int]]:
    """Tooth counts (ring fixed, sun in, carrier out) with exactly ``ratio`` = 1 + Z_r/Z_s,
    integer planets (coaxial), equal planet spacing, planets that fit, every gear >= ``min_teeth``.

    Parameters
    ----------
    ratio:
        The stage's reduction ratio [-] (> 2).
    planets:
        Number of planets [-].
    min_teeth:
        Fewest teeth of any gear [-].
    max_sun:
        Most teeth of the sun [-] (the search range).
    """
    ratio = check_number("ratio", ratio, gt=2, le=1e6)  # > 2: a ring-fixed planetary stage
    out = []
    for zs in range(min_teeth, max_sun + 1):
        zr = (ratio - 1.0) * zs
        if abs(zr - round(zr)) > 1e-9:
            continue
        zr = int(round(zr))
        if (zr - zs) % 2:
            continue
        zp = (zr - zs) // 2
        if zp < min_teeth or (zs + zr) % planets or not (zp + 2) < (zs + zp) * math.sin(math.pi / planets):
            continue
        out.append({"sun": zs, "planet": zp, "ring": zr})
    return out
