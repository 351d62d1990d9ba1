"""Video of a run: MuJoCo offscreen rendering, or a matplotlib animation without OpenGL.

:func:`write_video` replays a :class:`~.results.QuadrupedResult` (trunk pose and
crank angles; the passive joints follow from the leg kinematics) into a GIF (or
an MP4 where ``ffmpeg`` is installed). ``backend="auto"`` tries MuJoCo's
offscreen renderer first (headless: set ``MUJOCO_GL=egl`` or ``osmesa`` before
Python starts; :func:`~._mujoco.mujoco_module` sets ``egl`` when no display is
present and nothing was chosen) and falls back to a matplotlib side-view stick
animation (frames drawn on a plain :class:`matplotlib.figure.Figure`, no pyplot).
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

from ..._mujoco_gl import offscreen_renderer
from ...errors import ParameterError
from ...plotting import subplots
from ..fivebar import leg_pose
from ._mujoco import GLBackendError, mujoco_module
from .mjcf import ModelHandle, build_model, nominal_pose
from .params import LEG_NAMES, ServoParams, StepOptions
from .results import QuadrupedResult

__all__ = ["write_video", "mujoco_module", "check_video_path", "follow_camera", "offscreen_renderer", "GLBackendError"]


def check_video_path(path: str | Path) -> Path:
    """Validate a video file name before any computation (.gif, or .mp4 with ffmpeg)."""
    p = Path(path)
    ext = p.suffix.lower()
    if ext not in (".gif", ".mp4"):
        raise ParameterError(f"video file {str(p)!r}: the extension must be .gif or .mp4, got {ext or '(none)'!r}")
    if ext == ".mp4" and shutil.which("ffmpeg") is None:
        raise ParameterError(
            f"video file {str(p)!r}: writing .mp4 needs ffmpeg, which is not installed; use a .gif name"
        )
    if not p.parent.exists():
        raise ParameterError(f"video file {str(p)!r}: the directory {str(p.parent)!r} does not exist")
    return p


def _frame_index(t: np.ndarray, fps: float, max_frames: int | None) -> np.ndarray:
    times = np.arange(t[0], t[-1] + 1e-12, 1.0 / fps)
    idx = np.unique(np.clip(np.searchsorted(t, times), 0, t.size - 1))
    if max_frames is not None and idx.size > max_frames:
        idx = idx[np.linspace(0, idx.size - 1, max_frames).astype(int)]
    return idx


def _qpos_frames(result: QuadrupedResult, handle: ModelHandle, idx: np.ndarray) -> np.ndarray:
    m = handle.model
    geom = result.params.leg
    out = np.tile(m.qpos0, (idx.size, 1))
    out[:, :7] = result.states[idx, :7]
    q = result.joint_array("angle")[idx].reshape(idx.size, 4, 2)
    pose = leg_pose(geom, q)
    for i in (1, 2):
        d = pose.E - getattr(pose, f"B{i}")
        phi = np.arctan2(d[..., 1], d[..., 0])
        for L in range(4):
            out[:, handle.active_qpos[L, i - 1]] = q[:, L, i - 1]
            rel = phi[:, L] - q[:, L, i - 1]
            ref = m.qpos0[handle.passive_qpos[L, i - 1]]
            out[:, handle.passive_qpos[L, i - 1]] = rel + 2 * np.pi * np.round((ref - rel) / (2 * np.pi))
    return out


def follow_camera(mujoco: Any, qpos: np.ndarray) -> Any:
    """The videos' free camera (2.4 m away, azimuth 120 deg, 15 deg down) looking at the trunk of ``qpos``.

    Parameters
    ----------
    mujoco:
        The mujoco module.
    qpos:
        The model's generalized positions (the trunk's x, y first) [m].
    """
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance = 2.4
    cam.azimuth = 120.0
    cam.elevation = -15.0
    cam.lookat[:] = (qpos[0], qpos[1], 0.25)
    return cam


def _frames_mujoco(result: QuadrupedResult, idx: np.ndarray, width: int, height: int) -> list[np.ndarray]:
    mujoco = mujoco_module()
    opts = StepOptions(dt=float(result.info["dt"]), log_dt=1.0)
    handle = build_model(result.params, ServoParams(), opts, result.info["stance_point"])
    m = handle.model
    d = mujoco.MjData(m)
    qs = _qpos_frames(result, handle, idx)
    renderer = offscreen_renderer(mujoco, m, height, width)
    frames = []
    try:
        for q in qs:
            d.qpos[:] = q
            mujoco.mj_kinematics(m, d)
            renderer.update_scene(d, camera=follow_camera(mujoco, q))
            frames.append(renderer.render().copy())
    finally:
        renderer.close()
    return frames


def _frames_matplotlib(result: QuadrupedResult, idx: np.ndarray, width: int, height: int) -> list[np.ndarray]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.patches import Circle

    robot = result.params
    geom = robot.leg
    stance = np.asarray(result.info["stance_point"])
    px = float(nominal_pose(geom, stance)["P"][0])
    q = result.joint_array("angle").reshape(-1, 4, 2)
    frames: list[np.ndarray] = []
    dpi = 100
    fig, ax = subplots(figsize=(width / dpi, height / dpi), dpi=dpi, layout=None)
    canvas = FigureCanvasAgg(fig)
    hl, hh = robot.trunk_length / 2, robot.trunk_height / 2
    box = np.array([[-hl, -hh], [hl, -hh], [hl, hh], [-hl, hh], [-hl, -hh]])
    for k in idx:
        ax.clear()
        x, z = float(result["x"][k]), float(result["z"][k])
        qw, qx, qy, qz = result.states[k, 3:7]
        pitch = float(np.arcsin(np.clip(2 * (qw * qy - qz * qx), -1, 1)))
        bx, bz = _side_view(box, x, z, pitch)
        ax.fill(bx, bz, color="#d98c26", alpha=0.9)
        for L, name in enumerate(LEG_NAMES):
            o = robot.hip(name, px)
            pose = leg_pose(geom, q[k, L])
            col = "#1f4e99" if name[0] == "L" else "#7fa8e0"
            for chain in (("A1", "B1", "E"), ("A2", "B2", "E")):
                pts = np.array([getattr(pose, n) for n in chain]) + np.array([o[0], o[2]])
                wx, wz = _side_view(pts, x, z, pitch)
                ax.plot(wx, wz, "-o", color=col, ms=2, lw=2)
            pts = np.array([pose.E, pose.P]) + np.array([o[0], o[2]])
            wx, wz = _side_view(pts, x, z, pitch)
            ax.plot(wx, wz, "-", color=col, lw=2)
            ax.add_patch(Circle((wx[-1], wz[-1]), geom.foot_radius, color="0.15"))
        ax.axhline(0, color="#6b5a3a", lw=3)
        ax.set_xlim(x - 1.0, x + 1.0)
        ax.set_ylim(-0.1, 0.9)
        ax.set_aspect("equal")
        ax.set_title(f"t = {result.t[k]:.2f} s   v = {result['vx'][k]:+.3f} m/s", fontsize=9)
        ax.set_xlabel("x [m]")
        canvas.draw()
        frames.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
    return frames


def _side_view(p: np.ndarray, x: float, z: float, pitch: float) -> tuple[np.ndarray, np.ndarray]:
    """Trunk-frame (x, z) points to world (x, z): the trunk at (x, z), pitched (side view)."""
    c, s = np.cos(pitch), np.sin(pitch)
    return x + c * p[..., 0] + s * p[..., 1], z - s * p[..., 0] + c * p[..., 1]


def write_video(
    result: QuadrupedResult,
    path: str | Path,
    *,
    fps: float = 25.0,
    width: int = 640,
    height: int = 360,
    backend: str = "auto",
    max_frames: int | None = None,
) -> dict[str, Any]:
    """Write the gait of ``result`` to ``path`` (.gif, or .mp4 with ffmpeg).

    ``backend``: ``"mujoco"`` (offscreen OpenGL), ``"matplotlib"`` (no OpenGL) or
    ``"auto"`` (MuJoCo, falling back to matplotlib when no GL context can be made).
    Returns ``{"path", "backend", "frames", "fallback_reason"}``.

    Parameters
    ----------
    result:
        The finished run.
    path:
        Output file (.gif or .mp4).
    fps:
        Frames per second of simulated time [Hz] (> 0).
    width, height:
        Frame size [pixels].
    backend:
        ``"auto"``, ``"mujoco"`` or ``"matplotlib"``.
    max_frames:
        At most this many frames (None: no limit).
    """
    p = check_video_path(path)
    if backend not in ("auto", "mujoco", "matplotlib"):
        raise ParameterError(f"backend = {backend!r} must be 'auto', 'mujoco' or 'matplotlib'")
    if not (fps > 0):
        raise ParameterError(f"fps = {fps!r} must be > 0")
    result.raise_for_status()
    idx = _frame_index(result.t, fps, max_frames)
    used, why = backend, None
    if backend in ("auto", "mujoco"):
        try:
            frames = _frames_mujoco(result, idx, width, height)
            used = "mujoco"
        except Exception as exc:  # no GL context: fall back
            if backend == "mujoco":
                raise
            why = f"{type(exc).__name__}: {exc}"
            frames = _frames_matplotlib(result, idx, width, height)
            used = "matplotlib"
    else:
        frames = _frames_matplotlib(result, idx, width, height)
    _write_frames(frames, p, fps)
    return {"path": str(p), "backend": used, "frames": len(frames), "fallback_reason": why}


def _write_frames(frames: list[np.ndarray], p: Path, fps: float) -> None:
    if p.suffix.lower() == ".gif":
        from PIL import Image

        imgs = [Image.fromarray(f) for f in frames]
        imgs[0].save(p, save_all=True, append_images=imgs[1:], duration=int(round(1000 / fps)), loop=0, optimize=False)
        return
    h, w = frames[0].shape[:2]
    cmd = [
        "ffmpeg",
        "-y",
        "-loglevel",
        "error",
        "-f",
        "rawvideo",
        "-pix_fmt",
        "rgb24",
        "-s",
        f"{w}x{h}",
        "-r",
        f"{fps:g}",
        "-i",
        "-",
        "-pix_fmt",
        "yuv420p",
        "-vf",
        "pad=ceil(iw/2)*2:ceil(ih/2)*2",
        str(p),
    ]
    proc = subprocess.run(cmd, input=b"".join(np.ascontiguousarray(f).tobytes() for f in frames), capture_output=True)
    if proc.returncode != 0:
        raise ParameterError(f"ffmpeg failed writing {str(p)!r}: {proc.stderr.decode(errors='replace')[:300]}")
