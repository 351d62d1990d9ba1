"""Seabed variety for the multibody quadruped: a sloped or uneven floor, and soil patches.

A :class:`Terrain` is the floor the soil law acts on: its surface (``surface``: ``None``
for the flat plane ``z = 0``, a :class:`Slope` or a :class:`HeightMap`) and its soil
patches (``patches``: :class:`Patch` rectangles in x-y, each with its own soil preset;
elsewhere the run's ``soil``). The default ``Terrain()`` is today's flat floor, and the
loop then runs exactly the code it ran before (the same results, bit for bit).

On a non-flat surface the contact law is applied in the surface's local frame at the point
below the foot: the penetration is measured along the local normal ``n``,
``delta = R - (z_foot - h(x, y)) n_z`` (exact for a plane; for a height map the distance to
the tangent plane under the foot's centre), the normal force acts along ``n`` and the
friction in the tangent plane (axes ``t1``: the world x axis projected on the tangent plane,
``t2 = n x t1``). The kernels see the terrain as a packed float vector (:func:`pack`), read by
the compiled functions ``height_normal(ter, x, y) -> (z, nx, ny, nz)``, ``soil_at(ter, x, y)``
and ``contact_frame`` of :mod:`._kernels` (kept there, like every compiled function of the loop,
so that numba's on-disk cache follows their source; this module imports no numba).

Angles are radians here; degrees appear only at the command line (``--slope-deg``).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ...errors import ParameterError
from ..soil import SOIL_PRESETS, SoilParams

__all__ = [
    "Terrain",
    "Slope",
    "HeightMap",
    "Patch",
    "FLAT",
    "MAX_SLOPE",
    "pack",
    "load_terrain",
    "terrain_foot_forces",
]

#: steepest surface accepted (60 deg) [rad]: beyond it the quadruped's stance and the
#: normal-distance penetration are outside what the model describes
MAX_SLOPE = math.radians(60.0)


def _finite(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r} is not valid: must be a finite number") from None
    if not math.isfinite(v):
        raise ParameterError(f"{name} = {value!r} is not valid: must be a finite number")
    return v


@dataclass(frozen=True)
class Slope:
    """A plane through the origin rising at ``angle`` towards the azimuth ``direction``.

    The height is ``z = tan(angle) (x cos(direction) + y sin(direction))``.

    Parameters
    ----------
    angle : float
        Inclination from level [rad], 0 to 60 deg (:data:`MAX_SLOPE`).
    direction : float
        Azimuth of the uphill direction from the world x axis [rad] (0: uphill towards +x).
    """

    angle: float = 0.0
    direction: float = 0.0

    def __post_init__(self) -> None:
        a = _finite("slope angle", self.angle)
        d = _finite("slope direction", self.direction)
        if not 0.0 <= a <= MAX_SLOPE + 1e-12:
            raise ParameterError(
                f"slope angle = {a!r} rad ({math.degrees(a):.4g} deg) is not valid: must be in [0, {MAX_SLOPE:.6g}] rad "
                "(0 to 60 deg)"
            )
        object.__setattr__(self, "angle", a)
        object.__setattr__(self, "direction", d)

    def gradient(self) -> tuple[float, float]:
        """``(dz/dx, dz/dy)`` of the plane [-]."""
        t = math.tan(self.angle)
        return t * math.cos(self.direction), t * math.sin(self.direction)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"type": "slope", "angle": self.angle, "direction": self.direction}


@dataclass(frozen=True)
class HeightMap:
    """A height field on a regular grid, interpolated bilinearly (height and gradient).

    Outside the grid the height is that of the nearest edge (level beyond it).

    Parameters
    ----------
    x : sequence of float
        Grid abscissae, strictly increasing and evenly spaced, at least 2 [m].
    y : sequence of float
        Grid ordinates, strictly increasing and evenly spaced, at least 2 [m].
    z : array of float
        Heights ``z[i, j]`` at ``(x[i], y[j])``, shape ``(len(x), len(y))`` [m]; no cell may be
        steeper than 60 deg.
    """

    x: tuple[float, ...]
    y: tuple[float, ...]
    z: tuple[tuple[float, ...], ...]

    def __post_init__(self) -> None:
        axes = {}
        for name in ("x", "y"):
            try:
                a = np.asarray(getattr(self, name), dtype=float)
            except (TypeError, ValueError):
                raise ParameterError(f"height map {name} is not valid: must be a sequence of numbers") from None
            if a.ndim != 1 or a.size < 2 or not np.all(np.isfinite(a)):
                raise ParameterError(f"height map {name} = {a!r} is not valid: must be at least 2 finite numbers")
            step = np.diff(a)
            if not np.all(step > 0):
                i = int(np.argmin(step))
                raise ParameterError(
                    f"height map {name} is not valid: must be strictly increasing (monotone), but "
                    f"{name}[{i}] = {a[i]:g} >= {name}[{i + 1}] = {a[i + 1]:g}"
                )
            if np.max(np.abs(step - step[0])) > 1e-9 * max(1.0, abs(step[0])) + 1e-12 * np.max(np.abs(a)):
                raise ParameterError(f"height map {name} is not valid: must be evenly spaced (a regular grid)")
            axes[name] = a
        try:
            z = np.asarray(self.z, dtype=float)
        except (TypeError, ValueError):
            raise ParameterError("height map z is not valid: must be a 2-D array of numbers") from None
        if z.shape != (axes["x"].size, axes["y"].size) or not np.all(np.isfinite(z)):
            raise ParameterError(
                f"height map z is not valid: must be finite with shape (len(x), len(y)) = "
                f"({axes['x'].size}, {axes['y'].size}), got shape {z.shape}"
            )
        gx = np.diff(z, axis=0) / np.diff(axes["x"])[:, None]
        gy = np.diff(z, axis=1) / np.diff(axes["y"])[None, :]
        steep = max(float(np.max(np.abs(gx))), float(np.max(np.abs(gy))))
        if math.atan(steep) > MAX_SLOPE + 1e-9:
            raise ParameterError(
                f"height map z is not valid: a cell rises at {math.degrees(math.atan(steep)):.3g} deg, "
                "beyond the 60 deg limit"
            )
        object.__setattr__(self, "x", tuple(float(v) for v in axes["x"]))
        object.__setattr__(self, "y", tuple(float(v) for v in axes["y"]))
        object.__setattr__(self, "z", tuple(tuple(float(v) for v in row) for row in z))

    @classmethod
    def from_function(cls, x: Any, y: Any, fn: Any) -> HeightMap:
        """The height map sampling ``fn(X, Y)`` [m] on the grid ``x`` x ``y`` [m]."""
        X, Y = np.meshgrid(np.asarray(x, dtype=float), np.asarray(y, dtype=float), indexing="ij")
        return cls(tuple(np.asarray(x, dtype=float)), tuple(np.asarray(y, dtype=float)), np.asarray(fn(X, Y)))  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description."""
        return {"type": "heightmap", "x": list(self.x), "y": list(self.y), "z": [list(r) for r in self.z]}


@dataclass(frozen=True)
class Patch:
    """A rectangle of the floor, ``x_min <= x < x_max`` and ``y_min <= y < y_max``, with its own soil.

    Parameters
    ----------
    soil : SoilParams or str
        The patch's soil: a :class:`~aquarom.quadruped.soil.SoilParams` or a preset name.
    x_min : float
        Lower x edge [m] (default: unbounded).
    x_max : float
        Upper x edge [m] (default: unbounded).
    y_min : float
        Lower y edge [m] (default: unbounded).
    y_max : float
        Upper y edge [m] (default: unbounded).
    """

    soil: SoilParams | str
    x_min: float = -math.inf
    x_max: float = math.inf
    y_min: float = -math.inf
    y_max: float = math.inf

    def __post_init__(self) -> None:
        if isinstance(self.soil, str):
            if self.soil not in SOIL_PRESETS:
                raise ParameterError(
                    f"patch soil = {self.soil!r} is not valid: unknown soil preset (known: "
                    f"{', '.join(SOIL_PRESETS.names())})"
                )
            object.__setattr__(self, "soil", SOIL_PRESETS[self.soil])
        elif not isinstance(self.soil, SoilParams):
            raise ParameterError(f"patch soil = {self.soil!r} is not valid: must be a SoilParams or a preset name")
        for lo, hi in (("x_min", "x_max"), ("y_min", "y_max")):
            a, b = float(getattr(self, lo)), float(getattr(self, hi))
            if math.isnan(a) or math.isnan(b) or not a < b:
                raise ParameterError(
                    f"patch {lo} = {a!r}, {hi} = {b!r} m is not valid: must be numbers with {lo} < {hi}"
                )
            object.__setattr__(self, lo, a)
            object.__setattr__(self, hi, b)

    @property
    def law(self) -> SoilParams:
        """The patch's soil law."""
        assert isinstance(self.soil, SoilParams)
        return self.soil

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (unbounded edges as ``null``)."""
        edge = {k: (None if math.isinf(v) else v) for k, v in (("x_min", self.x_min), ("x_max", self.x_max))}
        edge.update({k: (None if math.isinf(v) else v) for k, v in (("y_min", self.y_min), ("y_max", self.y_max))})
        return {"soil": self.law.to_dict(), **edge}


@dataclass(frozen=True)
class Terrain:
    """The floor: its surface and its soil patches (the first patch containing a point wins).

    Parameters
    ----------
    surface : Slope, HeightMap or None
        The surface (``None``: the flat plane ``z = 0``).
    patches : sequence of Patch
        Soil patches; outside them the run's soil applies.
    """

    surface: Slope | HeightMap | None = None
    patches: tuple[Patch, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if self.surface is not None and not isinstance(self.surface, (Slope, HeightMap)):
            raise ParameterError(f"terrain surface = {self.surface!r} is not valid: must be None, Slope or HeightMap")
        patches = tuple(self.patches)
        for p in patches:
            if not isinstance(p, Patch):
                raise ParameterError(f"terrain patch = {p!r} is not valid: must be a Patch")
        object.__setattr__(self, "patches", patches)

    @property
    def is_flat(self) -> bool:
        """True for today's floor: level plane z = 0, one soil (the kernels' original path)."""
        flat_surface = self.surface is None or (isinstance(self.surface, Slope) and self.surface.angle == 0.0)
        return flat_surface and not self.patches

    def check_soil(self, soil: SoilParams) -> None:
        """Refuse patch soils the kernels cannot mix with ``soil`` (another damping mode)."""
        for p in self.patches:
            if p.law.damping_mode != soil.damping_mode:
                raise ParameterError(
                    f"patch soil {p.law.name!r} has damping_mode = {p.law.damping_mode!r}, the run's soil "
                    f"{soil.name!r} {soil.damping_mode!r}: patches must share the damping mode"
                )

    # -- evaluation in numpy (logs, placement, tests) -------------------------------------------
    def height_normal(self, x: Any, y: Any) -> tuple[np.ndarray, np.ndarray]:
        """Surface height ``z`` [m] and unit normal ``n`` (``(..., 3)``) at ``(x, y)`` [m] (arrays)."""
        from ._kernels import height_normal

        ter = pack(np.zeros(0), self)
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        z = np.empty(x.shape)
        n = np.empty((*x.shape, 3))
        for idx in np.ndindex(x.shape):
            zz, a, b, c = height_normal(ter, float(x[idx]), float(y[idx]))
            z[idx] = zz
            n[idx] = (a, b, c)
        return z, n

    def soil_index(self, x: Any, y: Any) -> np.ndarray:
        """Index of the soil at ``(x, y)`` [m]: 0 the run's soil, ``i + 1`` patch ``i``."""
        from ._kernels import soil_at

        ter = pack(np.zeros(0), self)
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        out = np.empty(x.shape, dtype=np.int64)
        for idx in np.ndindex(x.shape):
            out[idx] = soil_at(ter, float(x[idx]), float(y[idx]))
        return out

    def soils(self, soil: SoilParams) -> list[SoilParams]:
        """The soil of each index of :meth:`soil_index` (``soil``: the run's)."""
        return [soil, *(p.law for p in self.patches)]

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description (what :meth:`from_dict` and ``--terrain FILE`` read)."""
        return {
            "surface": None if self.surface is None else self.surface.to_dict(),
            "patches": [p.to_dict() for p in self.patches],
        }

    @classmethod
    def from_dict(cls, data: Any) -> Terrain:
        """A terrain from :meth:`to_dict`'s form (soils by preset name or as SoilParams fields)."""
        if not isinstance(data, dict):
            raise ParameterError(f"terrain = {data!r} is not valid: must be a JSON object")
        unknown = set(data) - {"surface", "patches"}
        if unknown:
            raise ParameterError(f"terrain key {sorted(unknown)[0]!r} is not valid: known keys are surface, patches")
        surf = data.get("surface")
        surface: Slope | HeightMap | None = None
        if surf is not None:
            if not isinstance(surf, dict) or surf.get("type") not in ("slope", "heightmap"):
                raise ParameterError(f"terrain surface = {surf!r} is not valid: type must be 'slope' or 'heightmap'")
            kw = {k: v for k, v in surf.items() if k != "type"}
            try:
                if surf["type"] == "slope":
                    if "angle_deg" in kw:
                        kw["angle"] = math.radians(_finite("slope angle_deg", kw.pop("angle_deg")))
                    if "direction_deg" in kw:
                        kw["direction"] = math.radians(_finite("slope direction_deg", kw.pop("direction_deg")))
                    surface = Slope(**kw)
                else:
                    surface = HeightMap(**kw)
            except TypeError as exc:
                raise ParameterError(f"terrain surface is not valid: {exc}") from None
        patches = []
        for p in data.get("patches") or []:
            if not isinstance(p, dict) or "soil" not in p:
                raise ParameterError(f"terrain patch = {p!r} is not valid: must be an object with a 'soil'")
            soil = p["soil"]
            if isinstance(soil, dict):
                soil = SoilParams(**soil)
            edges = {k: (math.inf if "max" in k else -math.inf) if p.get(k) is None else p[k] for k in _EDGES}
            extra = set(p) - {"soil", *_EDGES}
            if extra:
                raise ParameterError(
                    f"terrain patch key {sorted(extra)[0]!r} is not valid: known keys are soil, {_EDGES}"
                )
            patches.append(Patch(soil, **edges))
        return cls(surface, tuple(patches))


_EDGES = ("x_min", "x_max", "y_min", "y_max")

#: today's floor
FLAT = Terrain()


def load_terrain(path: str | os.PathLike[str]) -> Terrain:
    """A :class:`Terrain` from a JSON file (:meth:`Terrain.to_dict`'s form).

    Slope angles may be given as ``angle_deg`` / ``direction_deg`` in the file.

    Parameters
    ----------
    path : str or PathLike
        The JSON file.
    """
    try:
        with open(path, encoding="utf-8") as fh:
            data = json.load(fh)
    except OSError as exc:
        raise ParameterError(f"terrain file {os.fspath(path)!r} cannot be read: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise ParameterError(f"terrain file {os.fspath(path)!r} is not valid JSON: {exc}") from None
    return Terrain.from_dict(data)


def pack(base: np.ndarray, terrain: Terrain | None) -> np.ndarray:
    """The kernels' parameter vector: ``base`` followed by the packed terrain.

    The layout is :func:`aquarom.quadruped.multibody._kernels.pack_terrain`'s (with the compiled
    functions that read it).

    Parameters
    ----------
    base : numpy.ndarray
        The kernels' :class:`~._kernels.KernelParams` vector [SI].
    terrain : Terrain or None
        The terrain (``None``: flat).
    """
    from ._kernels import pack_terrain

    return pack_terrain(base, FLAT if terrain is None else terrain)


def terrain_foot_forces(terrain: Terrain, soil: SoilParams, radius: float, pos: Any, vel: Any) -> dict[str, np.ndarray]:
    """The soil law at feet ``pos``, ``vel`` (world, ``(..., 3)``) on ``terrain``, in each foot's local frame.

    What :func:`~.contact.foot_forces` returns on the flat floor (``force`` in world axes,
    ``penetration`` along the local normal, ``normal``, ``stick``, ``contact``), plus
    ``frame (..., 3, 3)``: the rows ``t1, t2, n`` (world) and ``soil_index (...)``.

    Parameters
    ----------
    terrain : Terrain
        The floor.
    soil : SoilParams
        The run's soil (outside the patches).
    radius : float
        Foot sphere radius [m].
    pos : array_like
        Foot centres, world frame, shape ``(..., 3)`` [m].
    vel : array_like
        Foot velocities, world frame, shape ``(..., 3)`` [m/s].
    """
    from ._kernels import terrain_frames
    from .contact import foot_forces

    pos = np.asarray(pos, dtype=float)
    vel = np.asarray(vel, dtype=float)
    shape = pos.shape[:-1]
    ter = pack(np.zeros(0), terrain)
    gap, idx, frame = terrain_frames(ter, np.ascontiguousarray(pos.reshape(-1, 3)))
    gap, idx, frame = gap.reshape(shape), idx.reshape(shape), frame.reshape((*shape, 3, 3))
    v_loc = np.einsum("...ij,...j->...i", frame, vel)
    p_loc = np.zeros(pos.shape)
    p_loc[..., 2] = gap
    out: dict[str, np.ndarray] = {}
    for s, law in enumerate(terrain.soils(soil)):
        mask = idx == s
        if s > 0 and not mask.any():
            continue
        part = foot_forces(law, radius, p_loc, v_loc)
        for key, val in part.items():
            if key not in out:
                out[key] = val.copy()
            else:
                out[key][mask] = val[mask]
    out["force"] = np.einsum("...ji,...j->...i", frame, out["force"])
    out["frame"] = frame
    out["soil_index"] = idx
    return out
