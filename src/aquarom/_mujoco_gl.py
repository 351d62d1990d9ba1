"""aquarom's one way to import MuJoCo: a headless GL backend is chosen before it loads.

Shared by every family that uses MuJoCo (the quadruped's multibody model and its environment, the
swimmer's ``model="mujoco"``), so it sits below them; :mod:`aquarom.quadruped.multibody._mujoco` and
:mod:`aquarom.quadruped.multibody.render` re-export it. A ``MUJOCO_GL`` that MuJoCo refuses at import
(``MUJOCO_GL=bogus``) is a :class:`GLBackendError` naming it and the remedy, not MuJoCo's traceback.

MuJoCo reads ``MUJOCO_GL`` once, when it is imported, and binds its GL context class then
(``egl``, ``osmesa``, or ``glfw``, which needs a display); setting the variable later changes
nothing in that process. Offscreen rendering (:func:`offscreen_renderer`) needs a headless backend on a
machine without a display. Every module of this package that needs mujoco calls
:func:`mujoco_module` (at function level: importing the package imports neither mujoco nor numba),
importing this module (which the package does) chooses it too, and the render path calls :func:`check_gl` before it makes a context, so a process whose mujoco
was imported elsewhere first (a plain ``import mujoco`` with ``MUJOCO_GL`` unset binds ``glfw``)
gets a :class:`GLBackendError` naming ``MUJOCO_GL`` and the remedy instead of MuJoCo's
``an OpenGL platform library has not been loaded`` (or an abort in C).
"""

from __future__ import annotations

import os
import sys
from types import ModuleType
from typing import Any

from .errors import AquaromError

__all__ = ["mujoco_module", "gl_backend", "check_gl", "offscreen_renderer", "GLBackendError"]

_HEADLESS = ("egl", "osmesa")
_REMEDY = (
    "set MUJOCO_GL=egl (or osmesa) in the environment before Python starts, or import "
    "aquarom.quadruped.multibody before mujoco (it sets MUJOCO_GL=egl when there is no display and nothing "
    "was chosen); or render with backend='matplotlib' (no OpenGL)"
)


class GLBackendError(AquaromError, RuntimeError):
    """MuJoCo cannot make an offscreen GL context in this process (the message names ``MUJOCO_GL`` and the remedy)."""


def _has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) or sys.platform != "linux"


def _choose_gl() -> None:
    """``MUJOCO_GL=egl`` when there is no display and nothing was chosen (once, before mujoco is imported)."""
    if "MUJOCO_GL" not in os.environ and not _has_display() and "mujoco" not in sys.modules:
        os.environ["MUJOCO_GL"] = "egl"


def mujoco_module() -> ModuleType:
    """Import mujoco, choosing a headless GL backend (EGL) when there is no display and none was chosen."""
    _choose_gl()
    try:
        import mujoco
    except RuntimeError as exc:  # mujoco refuses a MUJOCO_GL it does not know while it is imported
        if "MUJOCO_GL" not in str(exc):
            raise
        raise GLBackendError(
            f"MuJoCo refused MUJOCO_GL = {os.environ.get('MUJOCO_GL')!r} while it was imported ({exc}); "
            "set MUJOCO_GL=egl, osmesa or glfw (with a display), or unset it, before Python starts"
        ) from None
    return mujoco


# (importing this module chooses nothing: aquarom.quadruped.multibody's import calls _choose_gl, see its _mujoco)


def gl_backend(mujoco: Any) -> str:
    """The GL backend the imported ``mujoco`` bound (``"egl"``, ``"osmesa"``, ``"glfw"``, ``"cgl"``...) [-].

    ``"disabled"`` when MuJoCo was imported with rendering off (``MUJOCO_GL=disable``), ``"missing"``
    when its backend's libraries failed to import.

    Parameters
    ----------
    mujoco:
        The mujoco module.
    """
    ctx = getattr(mujoco, "GLContext", None)
    if ctx is None:
        return "disabled"
    module = getattr(ctx, "__module__", "") or ""
    if not module.startswith("mujoco.") or "gl_context" in module:
        return "missing"
    return module.split(".")[1]


def check_gl(mujoco: Any) -> str:
    """Refuse, with the remedy, a mujoco whose bound GL backend cannot render here; returns the backend [-].

    Parameters
    ----------
    mujoco:
        The mujoco module.

    Raises
    ------
    GLBackendError
        MuJoCo was imported with rendering disabled, with a backend whose libraries are missing, or
        with ``glfw`` on a Linux machine without a display (what a plain ``import mujoco`` before
        aquarom's does when ``MUJOCO_GL`` is unset).
    """
    backend = gl_backend(mujoco)
    env = os.environ.get("MUJOCO_GL")
    now = f"MUJOCO_GL is {env!r} now" if env is not None else "MUJOCO_GL is unset"
    if backend == "disabled":
        raise GLBackendError(f"MuJoCo was imported with rendering disabled ({now}); {_REMEDY}")
    if backend == "missing":
        try:
            mujoco.GLContext(1, 1)
        except Exception as exc:  # the placeholder raises the import error it recorded
            detail = str(exc)
        else:  # pragma: no cover - a placeholder that works is not a placeholder
            return backend
        raise GLBackendError(f"MuJoCo's GL backend could not be loaded ({now}): {detail}; {_REMEDY}")
    if backend == "glfw" and not _has_display():
        raise GLBackendError(
            f"MuJoCo was imported with the glfw GL backend, which needs a display, and this process has none "
            f"({now}; MuJoCo reads it only once, when it is first imported, so something imported mujoco before "
            f"aquarom could choose a headless backend); {_REMEDY}"
        )
    return backend


def offscreen_renderer(mujoco: Any, model: Any, height: int, width: int) -> Any:
    """``mujoco.Renderer(model, height, width)``, or a :class:`GLBackendError` naming ``MUJOCO_GL`` and the remedy.

    The GL backend MuJoCo bound at its import is checked first (:func:`check_gl`: a ``glfw``
    bound on a machine without a display is refused before any context is made); a context that still
    fails (missing EGL or OSMesa libraries, no device) is reported the same way, not as MuJoCo's
    ``FatalError``.

    Parameters
    ----------
    mujoco:
        The mujoco module (:func:`mujoco_module`).
    model:
        The ``mujoco.MjModel``.
    height, width:
        Frame size [pixels].
    """
    backend = check_gl(mujoco)
    try:
        return mujoco.Renderer(model, height, width)
    except Exception as exc:
        env = os.environ.get("MUJOCO_GL")
        raise GLBackendError(
            f"MuJoCo could not make an offscreen GL context with its {backend} backend (MUJOCO_GL = {env!r}): "
            f"{type(exc).__name__}: {exc}; try MUJOCO_GL=egl or MUJOCO_GL=osmesa (set before Python starts), "
            "or render with backend='matplotlib' (no OpenGL)"
        ) from exc
