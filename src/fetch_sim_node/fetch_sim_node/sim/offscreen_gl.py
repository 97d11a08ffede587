"""Is offscreen OpenGL available to MuJoCo here? (No mujoco import: it fixes MUJOCO_GL when imported.)

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when ``mujoco`` is first
imported (``egl``, ``osmesa`` or ``glfw``), so whether offscreen rendering works
can only be known by trying it in a fresh process: :func:`probe_offscreen_gl`
does that for each backend and says why each one failed.

    backend, reasons = probe_offscreen_gl()          # e.g. ("osmesa", {"egl": "EGLError ..."})
"""
from __future__ import annotations

import os
import subprocess
import sys

BACKENDS = ("osmesa", "egl")
NO_GL_HINT = ("install OSMesa (Debian/Ubuntu: apt-get install libosmesa6; scripts/setup.sh does it when run "
              "as root) or EGL (libegl1 with a GPU/mesa driver), then set MUJOCO_GL=osmesa or egl")

_PROBE = """
import mujoco
m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><light pos="0 0 1"/>'
                                   '<geom type="box" size=".1 .1 .1" rgba="1 0 0 1"/></worldbody></mujoco>')
d = mujoco.MjData(m)
mujoco.mj_forward(m, d)
with mujoco.Renderer(m, 32, 32) as r:
    r.update_scene(d)
    px = r.render()
assert px.shape == (32, 32, 3) and px.max() > 0, 'blank frame'
print('ok')
"""


def probe_backend(backend: str, timeout: float = 60.0, env: dict | None = None) -> str | None:
    """None if MuJoCo renders offscreen with MUJOCO_GL=backend in a fresh process (environment `env`,
    default this one's), else the reason."""
    env = dict(os.environ if env is None else env, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
    try:
        res = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True,
                             timeout=timeout)
    except subprocess.TimeoutExpired:
        return f"the probe did not finish in {timeout:g} s"
    if res.returncode == 0 and "ok" in res.stdout:
        return None
    lines = [line.strip() for line in (res.stderr or res.stdout).splitlines() if line.strip()]
    return lines[-1] if lines else f"exit code {res.returncode}"


def probe_offscreen_gl(backends=None) -> tuple[str | None, dict[str, str]]:
    """(the first backend that renders, {backend: why it failed}) over MUJOCO_GL (if set), osmesa, egl."""
    wanted = os.environ.get("MUJOCO_GL")
    order = list(backends) if backends else ([wanted] if wanted else []) + [b for b in BACKENDS if b != wanted]
    reasons: dict[str, str] = {}
    for backend in order:
        reason = probe_backend(backend)
        if reason is None:
            return backend, reasons
        reasons[backend] = reason
    return None, reasons


def explain_no_gl(reasons: dict[str, str]) -> str:
    tried = "; ".join(f"MUJOCO_GL={b}: {r}" for b, r in reasons.items()) or "no backend tried"
    return f"no offscreen OpenGL here ({tried}); {NO_GL_HINT}"
