"""The import boundaries: nothing under gargaml_learner/core imports rclpy or ROS message
packages; the learner's packages import only their own layer and lower ones (no edge from
ros/ to experiment/) and experiment/ has no import cycle; the ROS interface module
(fetch_sim_node.interface) loads neither rclpy nor MuJoCo; the learner's ROS side never
loads MuJoCo (the simulator's physics); gargaml_common, what the node and the learner share,
is the lowest layer: it imports neither of them, nor the simulator."""
from __future__ import annotations

from import_scan import imported_modules, package_imports, top_level_imports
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
    code = ("import sys, gargaml_learner.core, gargaml_learner.core.trainer; "
            "bad = [m for m in sys.modules if m.split('.')[0] in ('rclpy', 'gargaml_msgs', 'rosbags')]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_core_sources_import_no_simulator():
    """The core is environment-agnostic (issue 24): rewards come from the env's compute_reward,
    scripted policies from who builds the env, the in-process env from gargaml_learner.envs. No
    file under core/ imports fetch_sim_node or MuJoCo, also inside functions."""
    files = sorted(CORE.rglob("*.py"))
    assert len(files) >= 8
    for f in files:
        for n in imported_modules(f):
            assert not n.startswith(("fetch_sim_node", "mujoco")), f"{f.name} imports {n}"


def test_importing_the_core_trainer_loads_no_simulator():
    imports = "import gargaml_learner.core, gargaml_learner.core.trainer, gargaml_learner.core.registry"
    assert _loaded_after(imports, ("fetch_sim_node", "mujoco")) == []


def test_core_reward_types_are_the_simulators():
    """Config validates reward_type against names of its own (no simulator import): the simulator's."""
    from fetch_sim_node.sim.reward import REWARD_TYPES
    from gargaml_learner.core.config import REWARD_TYPES as CORE_REWARD_TYPES
    assert CORE_REWARD_TYPES == REWARD_TYPES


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


LEARNER = CORE.parent
# the learner's layers, lowest first: a module may import its own layer's and lower ones only.
# Layer 0: the package's top-level utility modules (safe_yaml, metrics_csv, tensorboard).
# envs (the in-process simulator handed to the core) sits above core, below ros.
LAYERS = {"core": 1, "bag": 2, "envs": 2, "ros": 3, "experiment": 4, "cli": 5}


def learner_import_graph() -> dict[str, set[str]]:
    """gargaml_learner module -> the gargaml_learner modules it imports (anywhere in the file:
    a deferred import is an edge too)."""
    graph = {}
    for f in sorted(LEARNER.rglob("*.py")):
        parts = f.relative_to(LEARNER.parent).with_suffix("").parts
        module = ".".join(parts[:-1] if f.name == "__init__.py" else parts)
        graph[module] = {m for m in package_imports(f, module) if m.split(".")[0] == "gargaml_learner"} - {module}
    return graph


def layer(module: str) -> int:
    parts = module.split(".")
    return LAYERS.get(parts[1], 0) if len(parts) > 1 else 0


def upward_edges(graph: dict[str, set[str]]) -> list[str]:
    return [f"{m} -> {d}" for m, deps in graph.items() for d in sorted(deps) if layer(d) > layer(m)]


def test_no_learner_module_imports_a_higher_layer():
    """e.g. ros/train_session importing experiment/ (its TensorBoard writer), as it did: the
    writer now sits below both."""
    graph = learner_import_graph()
    assert {"gargaml_learner.ros.train_session", "gargaml_learner.experiment.plots",
            "gargaml_learner.tensorboard"} <= set(graph)
    assert "gargaml_learner.tensorboard" in graph["gargaml_learner.ros.train_session"]  # the scan sees lazy imports
    assert upward_edges(graph) == []
    assert upward_edges({"gargaml_learner.ros.train_session": {"gargaml_learner.experiment.tensorboard"}})


def test_experiment_modules_import_each_other_without_cycles():
    """plots and report imported each other; the figure names they share live in spec.py."""
    prefix = "gargaml_learner.experiment."
    graph = {m: {d for d in deps if d.startswith(prefix)} for m, deps in learner_import_graph().items()
             if m.startswith(prefix)}
    assert prefix + "report" in graph[prefix + "evaluate"]  # edges are found
    assert import_cycles(graph) == []


import fetch_sim_node.interface as interface  # noqa: E402
import gargaml_learner.ros as learner_ros  # noqa: E402

INTERFACE = Path(interface.__file__).resolve()
LEARNER_ROS = Path(learner_ros.__file__).resolve().parent
#: the parts of fetch_sim_node the learner's ROS side may use: none of them loads MuJoCo
MUJOCO_FREE = ("fetch_sim_node.interface", "fetch_sim_node.sim.actions", "fetch_sim_node.sim.errors",
               "fetch_sim_node.sim.reward", "fetch_sim_node.sim.scripted")


def _loaded_after(imports: str, prefixes: tuple[str, ...]) -> list[str]:
    """Modules with one of `prefixes` that a fresh interpreter has loaded after `imports`."""
    code = (f"import sys; {imports}; "
            f"print([m for m in sys.modules if m.split('.')[0] in {prefixes!r}])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    return eval(r.stdout.strip().splitlines()[-1])


def test_interface_module_imports_only_the_standard_library():
    mods = top_level_imports(INTERFACE)
    # and the simulator's sizes, which flow from sim/ to the interface, never back
    assert mods and all(m.split(".")[0] in ("__future__", "dataclasses", "os", "re") or m == "sim.sizes"
                        for m in mods), mods


def test_the_simulator_package_imports_nothing_above_it():
    """sim/ is the bottom: no `from ..` (the node's package: interface, node, host), no ROS."""
    import ast
    sim = INTERFACE.parent / "sim"
    for f in sorted(sim.glob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level > 1:
                raise AssertionError(f"sim/{f.name} imports {'.' * node.level}{node.module or ''}")
        for n in imported_modules(f):
            assert not n.startswith(("rclpy", "gargaml", "fetch_sim_node")), f"sim/{f.name} imports {n}"


def test_importing_the_interface_loads_neither_rclpy_nor_mujoco():
    assert _loaded_after("import fetch_sim_node.interface", ("rclpy", "mujoco", "gargaml_msgs", "numpy")) == []


def test_the_node_logic_loads_no_ros():
    """host.py, commands.py and ownership.py are the node's logic without ROS (tested without a
    graph); only node.py and observation_messages.py know rclpy and the message types."""
    imports = "import fetch_sim_node.host, fetch_sim_node.commands, fetch_sim_node.ownership"
    assert _loaded_after(imports, ("rclpy", "gargaml_msgs", "gargaml_common", "geometry_msgs")) == []
    assert _loaded_after("import fetch_sim_node.node", ("rclpy", "gargaml_msgs"))   # the check can fail


def test_learner_ros_client_uses_only_mujoco_free_simulator_modules():
    """Every fetch_sim_node import of the learner's ROS code, also inside functions (the
    client once imported fetch_sim_node.node for a QoS constant and pulled in MuJoCo)."""
    # not run_cli / train_cli: they start simulators and list the tasks in their --help
    for name in ("sim_client.py", "lockstep.py", "task_groups.py", "learner_node.py", "goal_cli.py",
                 "__init__.py"):
        f = LEARNER_ROS / name
        for n in imported_modules(f):
            if n.startswith("fetch_sim_node") or n.startswith("mujoco"):
                assert n in MUJOCO_FREE, f"{f.name} imports {n}"


def test_the_lockstep_channel_knows_nothing_of_the_env_above_it():
    """The client's layers import one way (issue 24): sim_client (the VecGoalEnv) -> task_groups
    -> lockstep (the protocol). The channel imports neither of the others, nor numpy or the
    simulator's action and reward code: observation arrays and actions are the env's."""
    learner = "gargaml_learner.ros"
    channel = package_imports(LEARNER_ROS / "lockstep.py", f"{learner}.lockstep")
    assert not {f"{learner}.sim_client", f"{learner}.task_groups", "numpy"} & channel, channel
    assert not {n for n in channel if n.startswith("fetch_sim_node.sim.")} - {"fetch_sim_node.sim.errors"}, channel
    groups = package_imports(LEARNER_ROS / "task_groups.py", f"{learner}.task_groups")
    assert f"{learner}.lockstep" in groups and f"{learner}.sim_client" not in groups, groups


def test_importing_the_learner_ros_client_loads_no_mujoco():
    imports = ("import gargaml_learner.ros.sim_client, gargaml_learner.ros.learner_node, "
               "gargaml_common.ros_convert; from gargaml_learner.ros import RosSimClient")
    assert _loaded_after(imports, ("mujoco",)) == []


def test_reading_a_config_imports_no_torch():
    """A config (preset, run config.yaml) is read by tools that never train: no torch for them."""
    loaded = _loaded_after("from gargaml_learner.core import load_config, Config; load_config('budget')",
                           ("torch",))
    assert loaded == []
    assert _loaded_after("from gargaml_learner.core import Trainer", ("torch",))  # the check can fail


import gargaml_common  # noqa: E402

COMMON = Path(gargaml_common.__file__).resolve().parent
#: what the common layer must never import: the two packages above it, and the simulator
ABOVE_COMMON = ("fetch_sim_node", "gargaml_learner", "mujoco")


def test_the_common_package_imports_neither_the_node_nor_the_learner():
    """gargaml_common is the lowest shared layer (issue 24): the node and the learner import it,
    never the other way round, also inside functions."""
    files = sorted(COMMON.rglob("*.py"))
    assert {"stop_signals.py", "ros_session.py", "ros_convert.py"} <= {f.name for f in files}
    for f in files:
        for n in imported_modules(f):
            assert not n.startswith(ABOVE_COMMON), f"gargaml_common/{f.name} imports {n}"


def test_importing_the_common_package_loads_neither_the_node_nor_the_learner():
    imports = "import gargaml_common.ros_session, gargaml_common.ros_convert, gargaml_common.stop_signals"
    assert _loaded_after(imports, ABOVE_COMMON) == []
    # the check sees an upward import
    assert _loaded_after("import gargaml_common.ros_convert, fetch_sim_node.interface", ABOVE_COMMON)


def test_stop_signals_load_no_rclpy():
    """The experiment driver stops on signals without ROS: StopSignals is standard library only."""
    assert _loaded_after("import gargaml_common.stop_signals", ("rclpy", "gargaml_msgs", "numpy")) == []


def test_shared_utilities_live_in_the_common_package_only():
    """No copy of them is left in the node's package (they moved, issue 24)."""
    node_pkg = INTERFACE.parent
    assert not (node_pkg / "stop_signals.py").exists() and not (node_pkg / "ros_convert.py").exists()
    for package in (node_pkg, LEARNER):
        for f in sorted(package.rglob("*.py")):
            for n in imported_modules(f):
                assert not n.startswith(("fetch_sim_node.stop_signals", "fetch_sim_node.ros_convert")), \
                    f"{f} imports {n}"


def test_the_offscreen_gl_probe_loads_no_mujoco():
    """MuJoCo fixes its GL backend when first imported: the probe (in sim/, next to the renderer)
    must be importable before it, and importing fetch_sim_node.sim on its way loads no MuJoCo."""
    assert _loaded_after("import fetch_sim_node.sim.offscreen_gl", ("mujoco",)) == []
