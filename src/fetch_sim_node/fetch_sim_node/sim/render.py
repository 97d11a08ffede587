"""Offscreen rendering of a Fetch scene (no ROS): the camera framing the table, and GL probing.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when ``mujoco`` is first
imported (``egl``, ``osmesa`` or ``glfw``), so whether offscreen rendering works
can only be known by trying it in a fresh process: :func:`probe_offscreen_gl`
does that for each backend and says why each one failed.

    backend, reasons = probe_offscreen_gl()          # e.g. ("osmesa", {"egl": "EGLError ..."})
    renderer = TableRenderer(env, width=320, height=240)
    frame = renderer.render(env)                      # uint8 [240, 320, 3]
"""
from __future__ import annotations

import os
import subprocess
import sys

BACKENDS = ("osmesa", "egl")
NO_GL_HINT = ("install OSMesa (Debian/Ubuntu: apt-get install libosmesa6; scripts/setup.sh does it when run "
              "as root) or EGL (libegl1 with a GPU/mesa driver), then set MUJOCO_GL=osmesa or egl")

# A fixed view of the table from the front-left, above it: the robot, the object and the goal
# zones in frame for every task (goals lie around (1.35, 0.75, 0.42); Slide's reach to x ~ 1.6).
TABLE_LOOKAT = (1.35, 0.75, 0.45)
TABLE_DISTANCE = 2.0
TABLE_AZIMUTH = 135.0
TABLE_ELEVATION = -35.0
GOAL_SITE = "target0"   # the model's red goal marker (the physics never moves it: drawn at the goal here)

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


def table_camera():
    """A free MjvCamera that frames the table (the default view of images and videos)."""
    import mujoco
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = TABLE_LOOKAT
    cam.distance, cam.azimuth, cam.elevation = TABLE_DISTANCE, TABLE_AZIMUTH, TABLE_ELEVATION
    return cam


def probe_backend(backend: str, timeout: float = 60.0) -> str | None:
    """None if MuJoCo renders offscreen with MUJOCO_GL=backend in a fresh process, else the reason."""
    env = dict(os.environ, MUJOCO_GL=backend, PYOPENGL_PLATFORM=backend)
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


class TableRenderer:
    """mujoco.Renderer of an env's model with the table camera; follows model changes (set_task)."""

    def __init__(self, env, width: int = 320, height: int = 240, camera=None) -> None:
        import mujoco
        self._mujoco = mujoco
        self.size = (int(height), int(width))
        self.camera = camera if camera is not None else table_camera()
        self._model = env.model
        self._renderer = mujoco.Renderer(env.model, *self.size)

    def render(self, env, goal=None):
        """A uint8 [height, width, 3] frame of env's scene, the goal marker at `goal` (default env.goal)."""
        mujoco = self._mujoco
        if env.model is not self._model:   # another task's model: a renderer of that model
            self._renderer.close()
            self._model = env.model
            self._renderer = mujoco.Renderer(env.model, *self.size)
        goal = getattr(env, "goal", None) if goal is None else goal
        site = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_SITE, GOAL_SITE)
        if goal is not None and site >= 0:
            # site_xpos only feeds drawing; mj_kinematics recomputes it at the next physics step
            env.data.site_xpos[site] = goal
        self._renderer.update_scene(env.data, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
