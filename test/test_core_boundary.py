"""Nothing under gargaml_learner/core imports rclpy or ROS message packages."""
from __future__ import annotations

from import_scan import imported_modules
import subprocess
import sys
from pathlib import Path

import gargaml_learner.core as core

CORE = Path(core.__file__).resolve().parent
FORBIDDEN = ("rclpy", "gargaml_msgs", "std_msgs", "geometry_msgs", "sensor_msgs", "builtin_interfaces",
             "rosbags", "mcap_ros2", "gargaml_learner.ros", "gargaml_learner.bag")


def test_no_ros_imports_in_core_sources():
    files = sorted(CORE.rglob("*.py"))
    assert len(files) >= 8
    for f in files:
        for n in imported_modules(f):
            assert not n.startswith(FORBIDDEN), f"{f.name} imports {n}"


def test_importing_core_loads_no_ros_module():
    code = ("import sys, gargaml_learner.core, gargaml_learner.core.toy_env; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'gargaml_msgs', 'rosbags')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
