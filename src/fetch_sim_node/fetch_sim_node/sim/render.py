"""Offscreen rendering of a Fetch scene (no ROS): the camera framing the table, a renderer.

    renderer = TableRenderer(env, width=320, height=240)
    frame = renderer.render(env)                      # uint8 [240, 320, 3], goal marker at env.goal

Whether offscreen OpenGL works here is `offscreen_gl.probe_offscreen_gl()` (that module imports no
mujoco, which fixes MUJOCO_GL when imported; importing `fetch_sim_node.sim` loads no MuJoCo either).
"""
from __future__ import annotations

# A fixed view of the table from the front-left, above it: the robot, the object and the goal
# zones in frame for every task (goals lie around (1.35, 0.75, 0.42); Slide's reach to x ~ 1.6).
TABLE_LOOKAT = (1.35, 0.75, 0.45)
TABLE_DISTANCE = 2.0
TABLE_AZIMUTH = 135.0
TABLE_ELEVATION = -35.0
GOAL_SITE = "target0"   # the model's red goal marker (the physics never moves it: drawn at the goal here)


def table_camera():
    """A free MjvCamera that frames the table (the default view of images and videos)."""
    import mujoco
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = TABLE_LOOKAT
    cam.distance, cam.azimuth, cam.elevation = TABLE_DISTANCE, TABLE_AZIMUTH, TABLE_ELEVATION
    return cam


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
