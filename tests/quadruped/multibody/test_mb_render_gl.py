"""The offscreen GL backend: MuJoCo binds it once, at its first import; the render path refuses a backend that
cannot render here with a GLBackendError naming MUJOCO_GL and the remedy (never MuJoCo's FatalError or an
abort). Each case runs in a fresh interpreter with its own environment (no display)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

SRC = str(Path(__file__).resolve().parents[3] / "src")

_PROBE = """
import json, os, sys
FIRST
from aquarom.quadruped.multibody._mujoco import GLBackendError, gl_backend, mujoco_module
from aquarom.quadruped.multibody.render import offscreen_renderer
mujoco = mujoco_module()
m = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='.1'/></worldbody></mujoco>")
out = {"backend": gl_backend(mujoco), "env": os.environ.get("MUJOCO_GL")}
try:
    r = offscreen_renderer(mujoco, m, 24, 32)
    r.update_scene(mujoco.MjData(m))
    out["shape"] = list(r.render().shape)
    r.close()
except GLBackendError as exc:
    out["error"] = str(exc)
print(json.dumps(out))
"""


def _probe(first: str, **env: str) -> dict:
    e = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "DISPLAY")}
    e.pop("WAYLAND_DISPLAY", None)
    e.update(env)
    e["PYTHONPATH"] = os.pathsep.join([SRC, e.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    code = _PROBE.replace("FIRST", first)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]  # an error, not a crash
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_a_plain_import_mujoco_first_binds_glfw_and_is_refused_with_the_remedy():
    got = _probe("import mujoco")
    assert got["backend"] == "glfw" and got["env"] is None  # nothing chose a headless backend
    assert "shape" not in got
    err = got["error"]
    assert "glfw" in err and "MUJOCO_GL is unset" in err and "MUJOCO_GL=egl" in err and "before Python starts" in err


def test_importing_the_package_first_chooses_egl_for_a_later_plain_import():
    got = _probe("import aquarom.quadruped.multibody\nimport mujoco")
    assert got["env"] == "egl" and got["backend"] == "egl"
    # EGL renders where its libraries are; where they are not, the refusal names MUJOCO_GL
    assert got.get("shape") == [24, 32, 3] or "MUJOCO_GL" in got["error"]


def test_rendering_disabled_is_refused_naming_mujoco_gl():
    got = _probe("", MUJOCO_GL="disable")
    assert got["backend"] == "disabled"
    assert "rendering disabled" in got["error"] and "MUJOCO_GL is 'disable' now" in got["error"]


def test_a_backend_that_cannot_load_is_refused_with_its_cause():
    got = _probe("", MUJOCO_GL="egl", PYOPENGL_PLATFORM="osmesa")  # mujoco.egl refuses this PyOpenGL platform
    assert got["backend"] == "missing"
    assert "PYOPENGL_PLATFORM" in got["error"] and "MUJOCO_GL is 'egl' now" in got["error"]
