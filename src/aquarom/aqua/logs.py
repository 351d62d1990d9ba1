"""IMU logs of single-axis experiments: the schema, loading, writing.

A log is a CSV (``#`` comment lines allowed) or Parquet table with one row per IMU
sample; see :data:`LOG_SCHEMA` (rendered in the AQUA guide of the docs). Loading validates the file
before anything is computed: missing columns, NaN, non-numeric cells, commands
outside [-100, 100] % and a time column that does not strictly increase are
reported naming the file, the column, the row and the value; so are duplicated
column names.

Plausibility checks
    A log in the wrong units would fit without complaint and give wrong parameters, so
    loading also refuses (:class:`~aquarom.errors.DataFormatError`, naming the column,
    the evidence and the remedy) a log that looks like it uses other units than the
    schema's (see :func:`check_plausible`):

    * ``command_pct`` within [-1, 1]: a fraction, not percent (K1 would come out 100x too large);
    * ``angle_deg`` in radians or ``rate_deg_s`` in rad/s: the angle change and the
      integrated rate disagree by a factor near 180/pi = 57.3;
    * ``time_s`` in milliseconds: a median sample interval above 0.5 s (an IMU below
      2 Hz, for dynamics with a 0.25 s response time), or the integrated rate
      1000 times the angle change.

    ``plausibility=False`` (``--no-plausibility-checks`` on the command line) skips
    these checks for a log whose values really are so.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..dataio import Column, TableSchema, atomic_path
from ..errors import DataFormatError
from ..optimize.blas import with_single_threaded_blas

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "LOG_SCHEMA",
    "Experiment",
    "load_log",
    "load_logs",
    "write_log",
    "experiment_from_arrays",
    "check_plausible",
    "OVERRIDE",
]

#: How to skip the plausibility checks (named in their messages).
OVERRIDE = "pass --no-plausibility-checks (plausibility=False) if the values really are so"
#: A median sample interval above this [s] is taken as a time column in milliseconds.
MAX_SAMPLE_INTERVAL = 0.5

LOG_SCHEMA = TableSchema(
    name="AQUA IMU log",
    columns=(
        Column("time_s", "s", "sample time, strictly increasing", aliases=("time", "t")),
        Column(
            "command_pct",
            "%",
            "the axis command sent to the robot, in [-100, 100]",
            ge=-100.0,
            le=100.0,
            aliases=("command",),
        ),
        Column(
            "angle_deg",
            "deg",
            "measured body angle of the axis (pitch, roll or yaw); wrapped +-180 deg angles are unwrapped on load",
            aliases=("angle",),
        ),
        Column(
            "rate_deg_s",
            "deg/s",
            "measured body rate of the axis (optional: the initial rate when it is not fitted, the typical rate for a quadratic-damping start)",
            required=False,
            aliases=("rate",),
        ),
    ),
    time_column="time_s",
    min_rows=10,
)


@dataclass(frozen=True)
class Experiment:
    """One logged (or synthetic) single-axis experiment, in SI units.

    Attributes
    ----------
    name: label (the file name for a loaded log).
    t: sample times [s], shape ``(n,)``.
    command_pct: command at each sample [%] (held until the next sample).
    angle: measured body angle [rad].
    rate: measured body rate [rad/s] or ``None``.
    notes: what loading did (e.g. unwrapping).
    """

    name: str
    t: np.ndarray
    command_pct: np.ndarray
    angle: np.ndarray
    rate: np.ndarray | None = None
    notes: tuple[str, ...] = field(default=())

    @property
    def duration(self) -> float:
        """Time from the first to the last sample [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def n(self) -> int:
        """Number of samples [-]."""
        return int(self.t.size)

    def to_frame(self) -> pd.DataFrame:
        """The log as a DataFrame in the schema's units (deg, deg/s)."""
        import pandas as pd

        cols = {"time_s": self.t, "command_pct": self.command_pct, "angle_deg": np.degrees(self.angle)}
        if self.rate is not None:
            cols["rate_deg_s"] = np.degrees(self.rate)
        return pd.DataFrame(cols)


def experiment_from_arrays(
    t: ArrayLike,
    command_pct: ArrayLike,
    angle_deg: ArrayLike,
    rate_deg_s: ArrayLike | None = None,
    *,
    name: str = "<arrays>",
    plausibility: bool = True,
) -> Experiment:
    """An :class:`Experiment` from arrays in the log's units, validated like a file (``plausibility``: see
    :func:`check_plausible`): sample times ``t`` [s], ``command_pct`` [%], ``angle_deg`` [deg] and
    ``rate_deg_s`` [deg/s]."""
    import pandas as pd

    cols = {"time_s": t, "command_pct": command_pct, "angle_deg": angle_deg}
    if rate_deg_s is not None:
        cols["rate_deg_s"] = rate_deg_s
    try:
        df = pd.DataFrame(cols)
    except ValueError as exc:
        raise DataFormatError(f"{name}: columns have different lengths ({exc})") from exc
    df = LOG_SCHEMA.validate(df, source=name)
    if plausibility:
        check_plausible(df, name)
    return _from_frame(df, name)


@with_single_threaded_blas  # the tall least squares (LAPACK gelsd) in the same bits on any core count
def _scale_of_integrated_rate(t: np.ndarray, angle: np.ndarray, rate: np.ndarray) -> tuple[float, float]:
    """``(b, r2)``: the least-squares ``angle ~ a + b * integral(rate dt) + c t`` and its R^2 (NaN if undetermined)."""
    integ = np.concatenate([[0.0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(t))])
    A = np.column_stack([np.ones_like(t), integ, t - t[0]])
    if np.ptp(integ) == 0.0 or np.ptp(angle) == 0.0:
        return float("nan"), float("nan")
    coef, *_ = np.linalg.lstsq(A, angle, rcond=None)
    res = angle - A @ coef
    r2 = 1.0 - float(res @ res) / float(np.sum((angle - angle.mean()) ** 2))
    return float(coef[1]), r2


def check_plausible(df: pd.DataFrame, source: str) -> None:
    """Refuse a validated log frame whose values look like other units than the schema's.

    Raises :class:`~aquarom.errors.DataFormatError` naming the column, the evidence and
    the remedy (see the module docstring); ``plausibility=False`` on the loaders skips it.
    """
    import math

    u = df["command_pct"].to_numpy(dtype=float)
    umax = float(np.max(np.abs(u)))
    if 0.0 < umax <= 1.0:
        raise DataFormatError(
            f"{source}: column 'command_pct' stays within [-1, 1] (max |command| = {umax:g}), but the schema says "
            "percent in [-100, 100]: it looks like a fraction, and a fit would give K1 100x too large. "
            f"Remedy: write the command in percent (100 x the fraction), or {OVERRIDE}"
        )
    t = df["time_s"].to_numpy(dtype=float)
    dt_med = float(np.median(np.diff(t)))
    if dt_med > MAX_SAMPLE_INTERVAL:
        raise DataFormatError(
            f"{source}: column 'time_s' has a median sample interval of {dt_med:g} s ({1.0 / dt_med:.3g} Hz; the log "
            f"lasts {t[-1] - t[0]:.6g} s = {(t[-1] - t[0]) / 3600.0:.3g} h), implausible for an IMU log of dynamics "
            f"with a 0.25 s response time: it looks like milliseconds. Remedy: give the time in seconds "
            f"(time_s = time_ms / 1000), or {OVERRIDE}"
        )
    if "rate_deg_s" not in df.columns:
        return
    ang = df["angle_deg"].to_numpy(dtype=float)
    if ang.size > 1 and np.max(np.abs(np.diff(ang))) > 180.0:
        ang = np.unwrap(ang, period=360.0)
    b, r2 = _scale_of_integrated_rate(t, ang, df["rate_deg_s"].to_numpy(dtype=float))
    if not (math.isfinite(b) and r2 > 0.5):
        return  # too little motion (or too much noise) to compare the angle and the rate
    k = 180.0 / math.pi
    if 0.5 / k < b < 2.0 / k:
        what = (
            "column 'angle_deg' looks like radians (all |angle| < 2 pi)"
            if np.max(np.abs(ang)) < 2 * math.pi
            else "column 'angle_deg' and column 'rate_deg_s' are in different angle units"
        )
        raise DataFormatError(
            f"{source}: {what}: its changes are {1.0 / b:.3g} times smaller than the integrated 'rate_deg_s' "
            f"(180/pi = 57.3 would mean radians against degrees; R^2 = {r2:.3f}). Remedy: give the angle in "
            f"degrees (angle_deg = angle_rad x 57.2958), or {OVERRIDE}"
        )
    if 0.5 * k < b < 2.0 * k:
        raise DataFormatError(
            f"{source}: column 'rate_deg_s' looks like rad/s: the angle changes {b:.3g} times more than the "
            f"integrated rate (180/pi = 57.3 would mean rad/s against degrees; R^2 = {r2:.3f}). Remedy: give the "
            f"rate in deg/s (rate_deg_s = rate_rad_s x 57.2958), or {OVERRIDE}"
        )
    if 300.0 < b < 3000.0:
        raise DataFormatError(
            f"{source}: column 'time_s' looks like milliseconds: the angle changes {b:.4g} times more than the "
            f"rate integrated over 'time_s' (1000 would mean milliseconds; R^2 = {r2:.3f}). Remedy: give the time in "
            f"seconds (time_s = time_ms / 1000), or {OVERRIDE}"
        )


def _from_frame(df, name: str) -> Experiment:
    notes = []
    ang = df["angle_deg"].to_numpy(dtype=float)
    if ang.size > 1 and np.max(np.abs(np.diff(ang))) > 180.0:
        ang = np.unwrap(ang, period=360.0)
        notes.append("angle_deg unwrapped (jumps over 180 deg between samples)")
    rate = None
    if "rate_deg_s" in df.columns:
        rate = np.radians(df["rate_deg_s"].to_numpy(dtype=float))
    return Experiment(
        name=name,
        t=df["time_s"].to_numpy(dtype=float),
        command_pct=df["command_pct"].to_numpy(dtype=float),
        angle=np.radians(ang),
        rate=rate,
        notes=tuple(notes),
    )


def load_log(path: str | Path, *, plausibility: bool = True) -> Experiment:
    """Load and validate one log (CSV or Parquet) against :data:`LOG_SCHEMA`.

    ``plausibility``: also refuse a log that looks like other units than the schema's
    (a fractional command, radians, milliseconds; see :func:`check_plausible`).
    """
    df = LOG_SCHEMA.load(path)
    if plausibility:
        check_plausible(df, str(path))
    return _from_frame(df, str(path))


def load_logs(paths: Iterable[str | Path], *, plausibility: bool = True) -> list[Experiment]:
    """Load several logs; every file is validated before any is used (``plausibility``: see :func:`load_log`)."""
    paths = list(paths)
    if not paths:
        raise DataFormatError("no log files given")
    return [load_log(p, plausibility=plausibility) for p in paths]


def write_log(path: str | Path, frame: pd.DataFrame) -> Path:
    """Write a log DataFrame (schema columns) to CSV or Parquet atomically (temp file + rename)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".parquet", ".pq"):
        raise DataFormatError(f"{path}: unsupported file type {suffix!r}; use .csv or .parquet")
    LOG_SCHEMA.validate(frame, source=str(path))
    with atomic_path(path) as tmp:
        if suffix == ".csv":
            header = "".join(f"# {line}\n" for line in frame.attrs.get("header", []))
            with open(tmp, "w") as fh:
                fh.write(header)
                frame.to_csv(fh, index=False, float_format="%.9g")
        else:
            frame.to_parquet(tmp, index=False)
    return path
