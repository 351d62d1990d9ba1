"""IMU logs of single-axis experiments: the schema, loading, writing.

A log is a CSV (``#`` comment lines allowed) or Parquet table with one row per IMU
sample; see :data:`LOG_SCHEMA` (rendered in the AQUA guide of the docs). Loading validates the file
before anything is computed: missing columns, NaN, non-numeric cells, commands
outside [-100, 100] % and a time column that does not strictly increase are
reported naming the file, the column, the row and the value.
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

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["LOG_SCHEMA", "Experiment", "load_log", "load_logs", "write_log", "experiment_from_arrays"]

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
        return float(self.t[-1] - self.t[0])

    @property
    def n(self) -> int:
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
) -> Experiment:
    """An :class:`Experiment` from arrays in the log's units, validated like a file."""
    import pandas as pd

    cols = {"time_s": t, "command_pct": command_pct, "angle_deg": angle_deg}
    if rate_deg_s is not None:
        cols["rate_deg_s"] = rate_deg_s
    try:
        df = pd.DataFrame(cols)
    except ValueError as exc:
        raise DataFormatError(f"{name}: columns have different lengths ({exc})") from exc
    return _from_frame(LOG_SCHEMA.validate(df, source=name), name)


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


def load_log(path: str | Path) -> Experiment:
    """Load and validate one log (CSV or Parquet) against :data:`LOG_SCHEMA`."""
    df = LOG_SCHEMA.load(path)
    return _from_frame(df, str(path))


def load_logs(paths: Iterable[str | Path]) -> list[Experiment]:
    """Load several logs; every file is validated before any is used."""
    paths = list(paths)
    if not paths:
        raise DataFormatError("no log files given")
    return [load_log(p) for p in paths]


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
