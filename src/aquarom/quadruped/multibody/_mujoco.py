"""Moved to :mod:`aquarom._mujoco_gl` (below the families: the swimmer's MuJoCo model uses it too); re-exported here.

Importing this module (which the package does) still chooses a headless GL backend (``MUJOCO_GL=egl``
when there is no display and nothing was chosen), so that a later plain ``import mujoco`` binds it.
"""

from __future__ import annotations

from ..._mujoco_gl import GLBackendError, _choose_gl, check_gl, gl_backend, mujoco_module

__all__ = ["mujoco_module", "gl_backend", "check_gl", "GLBackendError"]

_choose_gl()
