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


def core_import_graph() -> dict[str, set[str]]:
    """module -> the core modules it imports (``from .x import`` anywhere in the file, function
    bodies and TYPE_CHECKING blocks included: a deferred import still ties the modules together)."""
    import ast
    graph: dict[str, set[str]] = {}
    for f in sorted(CORE.glob("*.py")):
        deps = set()
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                deps |= {node.module} if node.module else {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("gargaml_learner.core."):
                deps.add(node.module.split(".")[2])
        graph[f.stem] = deps - {f.stem}
    return graph


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every cycle found by a depth-first search, as [a, b, ..., a]."""
    cycles, done = [], set()

    def visit(node: str, path: list[str]) -> None:
        if node in path:
            cycles.append(path[path.index(node):] + [node])
            return
        if node in done:
            return
        for dep in sorted(graph.get(node, ())):
            visit(dep, path + [node])
        done.add(node)
    for module in sorted(graph):
        visit(module, [])
    return cycles


def test_core_modules_import_each_other_without_cycles():
    graph = core_import_graph()
    assert {"algorithms", "gargaml", "trainer", "registry"} <= set(graph)
    assert import_cycles(graph) == []
    # the check itself finds the cycle that used to be there
    assert import_cycles({"algorithms": {"gargaml"}, "gargaml": {"trainer"}, "trainer": {"algorithms"}})
