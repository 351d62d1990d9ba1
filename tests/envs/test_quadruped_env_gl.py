"""A GL backend that cannot render is a clear :class:`GLBackendError` naming ``MUJOCO_GL``, not MuJoCo's traceback.

Each case runs a fresh interpreter (MuJoCo reads ``MUJOCO_GL`` once, when it is imported) that prints
what it caught as JSON: the environment's ``render`` and the swimmer's ``model="mujoco"`` go through
the one shared GL chooser (:mod:`aquarom._mujoco_gl`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("mujoco")
pytest.importorskip("gymnasium")

SRC = str(Path(__file__).resolve().parents[2] / "src")

CATCH = """
import json
try:
{body}
    print(json.dumps({{"ok": True}}))
except Exception as exc:
    print(json.dumps({{"type": type(exc).__name__, "mro": [c.__name__ for c in type(exc).__mro__], "msg": str(exc)}}))
"""

ENV_RENDER = """
    from aquarom.envs.quadruped import SeabedQuadrupedEnv
    env = SeabedQuadrupedEnv(render_mode="rgb_array", width=32, height=24, settle_time=0.0)
    env.reset(seed=0)
    env.render()
"""

SWIMMER = """
    from aquarom.swimmer import TRIDENT, simulate
    simulate(TRIDENT, model="mujoco", strokes=1)
"""


def _caught(body: str, gl: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "PYOPENGL_PLATFORM")}
    env["MUJOCO_GL"] = gl
    env["PYTHONPATH"] = os.pathsep.join([SRC, env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    code = CATCH.format(body=body.strip("\n"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("body", [ENV_RENDER, SWIMMER], ids=["quadruped-env-render", "swimmer-mujoco"])
def test_an_unknown_mujoco_gl_is_a_gl_backend_error_naming_it(body):
    got = _caught(body, "bogus")
    assert got.get("type") == "GLBackendError", got
    assert "AquaromError" in got["mro"]  # the CLI turns it into one 'error:' line
    assert "MUJOCO_GL" in got["msg"] and "'bogus'" in got["msg"] and "egl" in got["msg"]


def test_the_envs_render_refuses_a_mujoco_without_rendering_naming_mujoco_gl():
    """MUJOCO_GL=disable: the physics runs, and it is ``render`` (the shared offscreen renderer) that refuses."""
    got = _caught(ENV_RENDER, "disable")
    assert got.get("type") == "GLBackendError", got
    assert "rendering disabled" in got["msg"] and "MUJOCO_GL" in got["msg"]


def test_the_probe_sees_a_working_run():
    """The checks above could pass by accident only if the probe always caught something: it does not."""
    got = _caught(SWIMMER, "disable")  # the swimmer's MuJoCo model never renders
    assert got == {"ok": True}
