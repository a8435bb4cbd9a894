"""package.xml names, with a rosdep key, every package the code imports (so rosdep installs it)."""
from __future__ import annotations

import ast
import sys
from pathlib import Path

import yaml
from catkin_pkg.package import parse_package

ROOT = Path(__file__).resolve().parents[1]
# Python modules -> their rosdep keys; a ROS package's module is its own key.
PYTHON_KEYS = {"numpy": "python3-numpy", "scipy": "python3-scipy", "numba": "python3-numba", "yaml": "python3-yaml",
               "can": "python3-can", "matplotlib": "python3-matplotlib", "tqdm": "python3-tqdm",
               "rosbags": "python3-rosbags-pip",
               "mcap": "python3-mcap-pip", "mcap_ros2": "python3-mcap-ros2-support-pip",
               "lz4": "python3-lz4-pip", "zstandard": "python3-zstandard-pip",
               "foxglove": "python3-foxglove-sdk-pip", "websockets": "python3-websockets-pip",
               "gymnasium": "python3-gymnasium-pip",
               "pytest": "python3-pytest", "hypothesis": "python3-hypothesis"}
ROS_MODULES = {"rclpy", "launch", "launch_ros", "ament_index_python", "tf2_ros", "bha_msgs", "tf2_msgs",
               "control_msgs", "robotino_msgs",
               "std_msgs", "geometry_msgs", "sensor_msgs", "visualization_msgs", "diagnostic_msgs", "std_srvs",
               "rosgraph_msgs", "builtin_interfaces", "rcl_interfaces", "action_msgs", "lifecycle_msgs"}
# The package itself, the test's own reader and the benchmark-only comparison (bench/ is not installed).
LOCAL = {"bha_ros", "catkin_pkg", "elastica"}
# Optional extras, imported only when asked for and named in the error when missing; rosdistro
# has no key for them: Dask for `--dask` (bha identify, the vector envs, bha babble; pip install
# dask distributed); Stable-Baselines3 and torch for the training example
# examples/train_reach_sb3.py (docs/learning.md), not needed by `make test` (its test skips).
OPTIONAL = {"dask", "distributed", "stable_baselines3", "torch"}


def _imports(paths) -> set[str]:
    found = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                found.add(node.module.split(".")[0])
    scripts = {p.stem for folder in ("test", "examples", "bench") for p in ROOT.joinpath(folder).glob("*.py")}
    return {m for m in found if m not in sys.stdlib_module_names and m not in LOCAL | OPTIONAL | scripts}


def _keys(modules: set[str]) -> set[str]:
    unknown = modules - ROS_MODULES - set(PYTHON_KEYS)
    assert not unknown, f"imports without a known rosdep key: {sorted(unknown)}: add them here and to package.xml"
    return {PYTHON_KEYS.get(m, m) for m in modules}


def test_every_import_is_a_declared_dependency():
    pkg = parse_package(str(ROOT / "package.xml"))   # also validates format 3
    run = {d.name for d in pkg.exec_depends + pkg.build_export_depends + pkg.build_depends}
    test = {d.name for d in pkg.test_depends}
    code = [*ROOT.joinpath("bha_ros").rglob("*.py"), *ROOT.joinpath("launch").glob("*.py")]
    missing_run = _keys(_imports(code)) - run
    assert not missing_run, f"package.xml lacks exec_depend {sorted(missing_run)}"
    tested = [*ROOT.joinpath("test").glob("*.py"), *ROOT.joinpath("examples").glob("*.py")]  # tests run examples
    missing_test = _keys(_imports(tested)) - run - test
    assert not missing_test, f"package.xml lacks test_depend {sorted(missing_test)}"


def test_keys_missing_from_rosdistro_are_defined_in_the_repository():
    defined = yaml.safe_load((ROOT / "rosdep" / "bha_ros.yaml").read_text())
    pkg = parse_package(str(ROOT / "package.xml"))
    ours = {d.name for d in pkg.exec_depends + pkg.test_depends} & {"python3-mcap-pip", "python3-mcap-ros2-support-pip",
                                                                 "python3-foxglove-sdk-pip", "python3-websockets-pip"}
    assert ours and ours <= set(defined)
    for key in ours:
        assert set(defined[key]) >= {"debian", "ubuntu"} and defined[key]["ubuntu"]["pip"]["packages"]
