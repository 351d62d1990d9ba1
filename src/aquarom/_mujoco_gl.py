"""The package's one way to import MuJoCo: a headless GL backend is chosen before it loads.

MuJoCo reads ``MUJOCO_GL`` once, when it is imported, and binds its GL context class then
(``egl``, ``osmesa``, or ``glfw``, which needs a display); setting the variable later changes
nothing in that process. Offscreen rendering (:mod:`.render`) needs a headless backend on a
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

from ...errors import AquaromError

__all__ = ["mujoco_module", "gl_backend", "check_gl", "GLBackendError"]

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
    import mujoco

    return mujoco


# chosen when the package is imported (it imports no mujoco), so that a later plain ``import mujoco`` binds it too
_choose_gl()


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
