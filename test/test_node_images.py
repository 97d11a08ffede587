"""InstanceCamera (the node's image frames, no ROS): camera choice, frame shape, following set_task.

MuJoCo fixes its GL backend when first imported, so each check runs in a fresh interpreter with
the backend the probe found; skipped (saying why) where no offscreen OpenGL works."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

CHECK = """
from fetch_sim_node.images import InstanceCamera
from fetch_sim_node.sim import FetchVecEnv
vec = FetchVecEnv(1, "FetchReach", seed=0)
vec.reset()
errors = []
cam = InstanceCamera(vec.envs[0], 64, 48, "no_such_camera", error=errors.append)
assert len(errors) == 1 and "image_camera 'no_such_camera' is not a camera of the model" in errors[0], errors
assert "head_camera_rgb" in errors[0] and errors[0].endswith("using the default view"), errors
frame = cam.render(vec.envs[0])
assert frame.shape == (48, 64, 3) and frame.dtype.name == "uint8" and frame.std() > 0
vec.set_task("FetchPush")                 # another model: the camera follows it
assert cam.render(vec.envs[0]).shape == (48, 64, 3)
named = InstanceCamera(vec.envs[0], 32, 24, "head_camera_rgb", error=errors.append)
assert named.camera == "head_camera_rgb" and len(errors) == 1
assert cam.enabled
cam.close()
cam.close()                               # twice is harmless
assert not cam.enabled
print("ok")
"""


def test_instance_camera_frames_follow_the_model():
    from fetch_sim_node.sim.offscreen_gl import explain_no_gl, probe_offscreen_gl
    backend, reasons = probe_offscreen_gl()
    if backend is None:
        pytest.skip(f"cannot test images: {explain_no_gl(reasons)}")
    r = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, timeout=120,
                       env=dict(os.environ, MUJOCO_GL=backend))
    assert r.returncode == 0 and r.stdout.strip().endswith("ok"), r.stdout + r.stderr
