"""Motor speed <-> ESC pulse width (PWM) maps (paper section 4.6, eq. 9, Fig. 13).

Two maps with the same interface (``pwm(speed)``, ``speed(pwm)``; speed in rad/s,
signed, negative = reverse; pulse widths in microseconds):

* :class:`PolynomialPWMMap` -- the paper's ninth-order polynomial (eq. 9) as
  published, PWM = P(rpm). It has no dead band (P(0) = 1501 us) and is used on
  its monotone branch over the ESC window only.
* :class:`TablePWMMap` -- fitted from a motor table (:class:`~.actuator.MotorTable`):
  monotone piecewise-cubic (PCHIP) interpolation on each side of the ESC's dead
  band [neutral - d, neutral + d], where the motor stands still. It refuses to
  extrapolate beyond the table (a :class:`ParameterError` names the value)
  unless built with ``extrapolate=True`` (then linear to the ESC's limits).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..contract import check_array
from ..errors import DataFormatError, ParameterError
from .actuator import MOTOR_PRESETS, RPM, MotorParams, MotorTable, bluerobotics_table4

__all__ = [
    "PAPER_PWM_COEFFICIENTS",
    "PolynomialPWMMap",
    "TablePWMMap",
    "PAPER_PWM_MAP",
    "table_pwm_map",
]

#: eq. 9: p1 ... p10 (highest power first), x in rpm, P in us
PAPER_PWM_COEFFICIENTS = (
    -4.873e-31,
    -5.102e-28,
    4.09e-23,
    1.817e-20,
    -9.129e-16,
    -3.2e-13,
    8.641e-09,
    1.638e-06,
    0.0662,
    1501.0,
)


@dataclass(frozen=True)
class PolynomialPWMMap:
    """PWM = P(rpm) with a polynomial (default: the paper's eq. 9, as published).

    ``motor`` gives the ESC window; the map is used on the branch through 0 rpm,
    between the speeds where P reaches the window's ends (the polynomial is
    monotone there; it is not outside).
    """

    coefficients: tuple[float, ...] = PAPER_PWM_COEFFICIENTS
    motor: MotorParams = MOTOR_PRESETS["bluerobotics-table4"]

    @property
    def poly(self) -> np.poly1d:
        """The polynomial P: PWM [us] of motor speed [rpm] (:class:`numpy.poly1d`, highest power first)."""
        return np.poly1d(self.coefficients)

    def speed_range(self) -> tuple[float, float]:
        """Speeds [rad/s] where P reaches pwm_min_us and pwm_max_us on the branch through 0."""
        out = []
        for target, sgn in ((self.motor.pwm_min_us, -1), (self.motor.pwm_max_us, 1)):
            r = (self.poly - target).roots
            r = np.real(r[np.abs(np.imag(r)) < 1e-9 * np.maximum(1.0, np.abs(r))])
            r = r[np.sign(r) == sgn] if np.any(np.sign(r) == sgn) else r
            out.append(float(r[np.argmin(np.abs(r))]) * RPM)
        return out[0], out[1]

    def is_monotone(self, n: int = 20001) -> bool:
        """True if P' > 0 over :meth:`speed_range`."""
        lo, hi = self.speed_range()
        x = np.linspace(lo / RPM, hi / RPM, n)
        return bool(np.all(self.poly.deriv()(x) > 0))

    def pwm(self, speed: ArrayLike) -> np.ndarray:
        """PWM [us] for signed motor speed [rad/s]; refuses speeds outside :meth:`speed_range`."""
        s = check_array("speed", speed, "rad/s")
        lo, hi = self.speed_range()
        if s.size and (float(s.min()) < lo * (1 + 1e-12) - 1e-12 or float(s.max()) > hi * (1 + 1e-12) + 1e-12):
            bad = float(s.min()) if float(s.min()) < lo else float(s.max())
            raise ParameterError(
                f"speed = {bad / RPM:.6g} rpm is outside the polynomial map's range "
                f"[{lo / RPM:.6g}, {hi / RPM:.6g}] rpm (the ESC window {self.motor.pwm_min_us:g}-{self.motor.pwm_max_us:g} us)"
            )
        return self.poly(s / RPM)

    def speed(self, pwm_us: ArrayLike) -> np.ndarray:
        """Signed motor speed [rad/s] for PWM [us] (inverse on the monotone branch, bisection)."""
        p = np.asarray(pwm_us, dtype=float)
        self.motor.check_pwm(p)
        lo, hi = self.speed_range()
        a = np.full(p.shape, lo / RPM)
        b = np.full(p.shape, hi / RPM)
        P = self.poly
        p = np.clip(p, self.motor.pwm_min_us, self.motor.pwm_max_us)
        for _ in range(80):
            mid = 0.5 * (a + b)
            up = P(mid) < p
            a = np.where(up, mid, a)
            b = np.where(up, b, mid)
        return 0.5 * (a + b) * RPM

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description: kind, degree, coefficients, PWM at 0 rpm [us], speed range [rpm], monotone."""
        lo, hi = self.speed_range()
        return {
            "kind": "polynomial",
            "degree": len(self.coefficients) - 1,
            "coefficients": list(self.coefficients),
            "pwm_at_0_rpm": float(self.poly(0.0)),
            "speed_range_rpm": [lo / RPM, hi / RPM],
            "monotone": self.is_monotone(),
        }


@dataclass(frozen=True)
class TablePWMMap:
    """Monotone PWM map fitted to a motor table, with the ESC dead band.

    Speeds are zero for |pwm - neutral| <= dead band. Outside, on each side, the
    map interpolates the table's rows (PCHIP, monotone) from the dead-band edge
    (speed 0) to the last row; beyond the last row it raises, unless
    ``extrapolate`` (linear continuation of the last segment to the ESC limit).
    """

    table: MotorTable
    motor: MotorParams
    extrapolate: bool = False

    def __post_init__(self) -> None:
        n, d = self.motor.pwm_neutral_us, self.motor.dead_band_us
        pw, sp = self.table.pwm_us, self.table.speed
        inside = (np.abs(pw - n) <= d) & (sp != 0)
        if inside.any():
            raise DataFormatError(
                f"{self.table.source}: row pwm_us = {pw[inside][0]:g} lies in the dead band {n - d:g}-{n + d:g} us "
                f"but has speed {sp[inside][0] / RPM:g} rpm"
            )
        for side, name in ((pw > n + d, "forward"), (pw < n - d, "reverse")):
            s = sp[side]
            if s.size == 0:
                raise DataFormatError(f"{self.table.source}: no {name} rows outside the dead band")
            if name == "forward" and (np.any(s <= 0) or np.any(np.diff(s) <= 0)):
                raise DataFormatError(f"{self.table.source}: forward speeds must be positive and increase with pwm_us")
            if name == "reverse" and (np.any(s >= 0) or np.any(np.diff(s) <= 0)):
                raise DataFormatError(f"{self.table.source}: reverse speeds must be negative and increase with pwm_us")
        self.motor.check_pwm(pw, what=f"{self.table.source}: pwm_us")

    # the two monotone branches as (pwm knots, speed knots)
    def _branch(self, forward: bool) -> tuple[np.ndarray, np.ndarray]:
        n, d = self.motor.pwm_neutral_us, self.motor.dead_band_us
        pw, sp = self.table.pwm_us, self.table.speed
        if forward:
            m = pw > n + d
            x = np.concatenate([[n + d], pw[m]])
            y = np.concatenate([[0.0], sp[m]])
        else:
            m = pw < n - d
            x = np.concatenate([pw[m], [n - d]])
            y = np.concatenate([sp[m], [0.0]])
        return x, y

    def _interp(self, xk: np.ndarray, yk: np.ndarray, x: np.ndarray) -> np.ndarray:
        from scipy.interpolate import PchipInterpolator

        if xk.size == 2:
            return np.interp(x, xk, yk)
        return PchipInterpolator(xk, yk, extrapolate=False)(x)

    def speed_range(self) -> tuple[float, float]:
        """(most negative, most positive) speed the map covers [rad/s]."""
        if self.extrapolate:
            return float(self.speed(self.motor.pwm_min_us)), float(self.speed(self.motor.pwm_max_us))
        return float(self.table.speed.min()), float(self.table.speed.max())

    def pwm_range(self) -> tuple[float, float]:
        """(shortest, longest) pulse the map covers [us]."""
        if self.extrapolate:
            return self.motor.pwm_min_us, self.motor.pwm_max_us
        return float(self.table.pwm_us.min()), float(self.table.pwm_us.max())

    def speed(self, pwm_us: ArrayLike) -> np.ndarray:
        """Signed motor speed [rad/s] at PWM [us]; 0 inside the dead band."""
        p = np.asarray(pwm_us, dtype=float)
        self.motor.check_pwm(p)
        p = np.clip(p, self.motor.pwm_min_us, self.motor.pwm_max_us)
        lo, hi = self.pwm_range()
        if p.size and (float(p.min()) < lo or float(p.max()) > hi):
            bad = float(p.min()) if float(p.min()) < lo else float(p.max())
            raise ParameterError(
                f"PWM = {bad:.6g} us is beyond the motor table's {lo:g}-{hi:g} us; refusing to extrapolate "
                f"(build the map with extrapolate=True to continue the last segment linearly)"
            )
        n, d = self.motor.pwm_neutral_us, self.motor.dead_band_us
        out = np.zeros(p.shape)
        for fwd in (True, False):
            xk, yk = self._branch(fwd)
            m = (p > n + d) if fwd else (p < n - d)
            if not np.any(m):
                continue
            pv = p[m]
            v = self._interp(xk, yk, np.clip(pv, xk[0], xk[-1]))
            # linear continuation beyond the knots (only reachable with extrapolate=True)
            if fwd:
                slope = (yk[-1] - yk[-2]) / (xk[-1] - xk[-2])
                v = np.where(pv > xk[-1], yk[-1] + slope * (pv - xk[-1]), v)
            else:
                slope = (yk[1] - yk[0]) / (xk[1] - xk[0])
                v = np.where(pv < xk[0], yk[0] + slope * (pv - xk[0]), v)
            out[m] = v
        return out

    def pwm(self, speed: ArrayLike) -> np.ndarray:
        """PWM [us] for signed speed [rad/s]: the dead-band edge for speeds -> 0, neutral at 0."""
        s = check_array("speed", speed, "rad/s")
        lo, hi = self.speed_range()
        if s.size and (float(s.min()) < lo - 1e-12 or float(s.max()) > hi + 1e-12):
            bad = float(s.min()) if float(s.min()) < lo else float(s.max())
            raise ParameterError(
                f"speed = {bad / RPM:.6g} rpm is beyond the map's range [{lo / RPM:.6g}, {hi / RPM:.6g}] rpm "
                f"(rated {self.motor.rated_speed / RPM:.6g} rpm); refusing to extrapolate"
            )
        out = np.full(s.shape, self.motor.pwm_neutral_us)
        plo, phi = self.pwm_range()
        for fwd in (True, False):
            m = (s > 0) if fwd else (s < 0)
            if not np.any(m):
                continue
            xk, yk = self._branch(fwd)
            # invert the monotone branch by bisection on pwm
            a = np.full(int(m.sum()), xk[0] if fwd else plo)
            b = np.full(int(m.sum()), phi if fwd else xk[-1])
            target = s[m]
            for _ in range(60):
                mid = 0.5 * (a + b)
                up = self.speed(mid) < target
                a = np.where(up, mid, a)
                b = np.where(up, b, mid)
            out[m] = 0.5 * (a + b)
        return out

    def describe(self) -> dict[str, Any]:
        """A JSON-ready description: kind, table source and rows, dead band and neutral [us], speed range [rpm]."""
        lo, hi = self.speed_range()
        return {
            "kind": "table (monotone PCHIP with dead band)",
            "source": self.table.source,
            "rows": int(self.table.pwm_us.size),
            "dead_band_us": self.motor.dead_band_us,
            "neutral_us": self.motor.pwm_neutral_us,
            "speed_range_rpm": [lo / RPM, hi / RPM],
            "extrapolate": self.extrapolate,
        }


def table_pwm_map(
    table: MotorTable | None = None, motor: MotorParams | None = None, *, extrapolate: bool = False
) -> TablePWMMap:
    """The fitted map for a motor table (default: the paper's Table 4 and its motor preset)."""
    table = bluerobotics_table4() if table is None else table
    motor = MotorParams.from_table(table) if motor is None else motor
    return TablePWMMap(table=table, motor=motor, extrapolate=extrapolate)


PAPER_PWM_MAP = PolynomialPWMMap()
