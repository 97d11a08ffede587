"""ROS packaging as rosdep and a ROS reviewer read it: a licence, and every import declared.

`rosdep install --from-paths src` installs what the package.xml files declare, so a module
imported by the code but missing there breaks a ROS install that never saw requirements.txt.
"""
from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
PYTHON_PACKAGES = ("gargaml_common", "fetch_sim_node", "gargaml_learner")

# import (top level, or a dotted prefix) -> the rosdep keys it needs
ROSDEP_KEYS = {
    "numpy": ["python3-numpy"],
    "mujoco": ["python3-mujoco-pip"],
    "torch": ["python3-torch"],
    "torch.utils.tensorboard": ["python3-tensorboard-pip"],
    "yaml": ["python3-yaml"],
    "tqdm": ["python3-tqdm"],
    "matplotlib": ["python3-matplotlib"],
    "imageio": ["python3-imageio", "python3-imageio-ffmpeg-pip"],  # .mp4 through imageio-ffmpeg
    "rosbags": ["python3-rosbags-pip"],
    "mcap": ["python3-mcap-pip"],
    "rliable": ["python3-rliable-pip"],
    "ray": ["python3-ray-pip"],
}
# keys rosdistro's rosdep/python.yaml defines (checked against ros/rosdistro 662921b); any other
# key must come from the repository's rosdep.yaml
ROSDISTRO_KEYS = {"python3-numpy", "python3-mujoco-pip", "python3-torch", "python3-tensorboard-pip",
                  "python3-yaml", "python3-tqdm", "python3-matplotlib", "python3-imageio",
                  "python3-rosbags-pip", "python3-pytest", "python3-pytest-timeout", "python3-hypothesis"}


def imported_modules(package_dir: Path) -> set[str]:
    """Every absolute module name imported anywhere in the package, lazy imports included."""
    names: set[str] = set()
    for path in package_dir.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                names.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module)
    return names


def declared(package: str) -> set[str]:
    root = ET.parse(ROOT / "src" / package / "package.xml").getroot()
    return {e.text.strip() for e in root if e.tag in ("depend", "exec_depend", "test_depend")}


def needed_keys(module: str) -> list[str] | None:
    """The rosdep keys of one imported module; [] for the standard library; None if unknown."""
    top = module.split(".")[0]
    if top in sys.stdlib_module_names or top == "__future__":
        return []
    keys = [k for prefix, ks in ROSDEP_KEYS.items() if module == prefix or module.startswith(prefix + ".")
            for k in ks]
    if keys:
        return keys
    if top.endswith("_msgs") or top in {"rclpy", "rcl_interfaces", "ament_index_python", "fetch_sim_node",
                                        "gargaml_common"}:
        return [top]  # ROS packages are their own rosdep keys
    return None


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_every_imported_library_is_a_declared_dependency(package):
    have = declared(package)
    missing, unknown = set(), set()
    for module in imported_modules(ROOT / "src" / package / package):
        if module.split(".")[0] == package:
            continue
        keys = needed_keys(module)
        if keys is None:
            unknown.add(module)
        else:
            missing.update(k for k in keys if k not in have)
    assert not unknown, f"{package} imports {sorted(unknown)}: add its rosdep key to ROSDEP_KEYS and package.xml"
    assert not missing, f"src/{package}/package.xml lacks {sorted(missing)}"


def test_keys_rosdistro_lacks_are_defined_in_the_repository_rosdep_file():
    local = yaml.safe_load((ROOT / "rosdep.yaml").read_text())
    used = set().union(*(declared(p) for p in (*PYTHON_PACKAGES, "gargaml_msgs")))
    python_keys = {k for k in used if k.startswith("python3-")}
    assert python_keys - ROSDISTRO_KEYS <= set(local), sorted(python_keys - ROSDISTRO_KEYS - set(local))
    assert set(local) <= python_keys, f"rosdep.yaml defines unused keys {sorted(set(local) - python_keys)}"
    for key, rule in local.items():
        assert rule["*"]["pip"]["packages"], key


def test_a_license_file_matches_every_package_xml():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License")
    for package in (*PYTHON_PACKAGES, "gargaml_msgs"):
        root = ET.parse(ROOT / "src" / package / "package.xml").getroot()
        assert root.findtext("license") == "MIT", package


def test_the_check_catches_an_undeclared_import(tmp_path):
    """The scan sees a lazy import inside a function, and an unknown library is not waved through."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "m.py").write_text("def f():\n    import rliable\n    from scipy import stats\n")
    modules = imported_modules(pkg)
    assert modules == {"rliable", "scipy"}
    assert needed_keys("rliable") == ["python3-rliable-pip"] and needed_keys("scipy") is None
    assert needed_keys("torch.utils.tensorboard") == ["python3-torch", "python3-tensorboard-pip"]


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_each_python_package_is_a_complete_ament_python_package(package):
    """What colcon and `ros2 run` need of an ament_python package: the build type, the ament
    resource marker that setup.py installs, and setup.cfg's script directory."""
    src = ROOT / "src" / package
    root = ET.parse(src / "package.xml").getroot()
    assert root.findtext("name") == package
    assert root.find("export").findtext("build_type") == "ament_python"
    assert (src / "resource" / package).is_file()
    assert f'package_name = "{package}"' in (src / "setup.py").read_text()
    assert f"$base/lib/{package}" in (src / "setup.cfg").read_text()
    assert (src / package / "__init__.py").is_file()


def test_the_node_and_the_learner_depend_on_the_common_package():
    for package in ("fetch_sim_node", "gargaml_learner"):
        assert "gargaml_common" in declared(package), package
