"""Offscreen frames of one simulator instance for the node's image topic, without ROS.

`InstanceCamera` renders an instance's scene from a camera of its model or the fixed table view
(`sim.render.table_camera`) and follows model changes (set_task loads another model). The node
(node.py) wraps each frame in a sensor_msgs/Image; needs an offscreen OpenGL (MUJOCO_GL=egl|osmesa).
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from .sim.render import table_camera


class InstanceCamera:
    """mujoco.Renderer of `env`'s model, `height` x `width`. `camera`: a camera of the model (a
    name it lacks is reported through `error` and the table view used); empty: the table view.
    Renders one frame at once, so a missing OpenGL raises here, not at the first image."""

    def __init__(self, env, width: int, height: int, camera: str = "",
                 error: Callable[[str], None] = lambda _text: None):
        import mujoco
        self._mujoco = mujoco
        if camera and mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
            names = [mujoco.mj_id2name(env.model, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(env.model.ncam)]
            error(f"image_camera {camera!r} is not a camera of the model "
                  f"(cameras: {', '.join(names)}); using the default view")
            camera = ""
        self.camera = camera if camera else table_camera()
        self.size = (int(height), int(width))
        self._renderer = mujoco.Renderer(env.model, *self.size)
        self._model = env.model
        self._renderer.update_scene(env.data, camera=self.camera)
        self._renderer.render()

    @property
    def enabled(self) -> bool:
        """False once closed, or when rendering another model failed."""
        return self._renderer is not None

    def render(self, env) -> np.ndarray:
        """A uint8 [height, width, 3] frame of `env`'s scene (a renderer of its model if it changed)."""
        if env.model is not self._model:      # set_task loaded another model
            self.close()
            self._renderer = self._mujoco.Renderer(env.model, *self.size)
            self._model = env.model
        self._renderer.update_scene(env.data, camera=self.camera)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            renderer, self._renderer = self._renderer, None
            renderer.close()
