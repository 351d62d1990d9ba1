"""The package's one way to import MuJoCo: a headless GL backend is chosen before it loads.

MuJoCo reads ``MUJOCO_GL`` when it is imported; offscreen rendering
(:mod:`.render`) needs it set on a machine without a display. Every module of
this package that needs mujoco calls :func:`mujoco_module` (at function level:
importing the package imports neither mujoco nor numba).
"""

from __future__ import annotations

import os
from types import ModuleType

__all__ = ["mujoco_module"]


def mujoco_module() -> ModuleType:
    """Import mujoco, choosing a headless GL backend (EGL) when there is no display and none was chosen."""
    if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY"):
        os.environ["MUJOCO_GL"] = "egl"
    import mujoco

    return mujoco
