"""Imports point down (docs/architecture.md, "Layers"), checked on the source with ast.

Every import counts: module level, inside functions, under `if TYPE_CHECKING:`. Three
layers, bottom-up: the library (every sub-package but nodes/ and subcommands/, and the
top-level modules not named below), the nodes (bha_ros/nodes/), the application (the
entry points in APPLICATION). An import may point to its own layer or one below, never up;
no two rooms (a sub-package, or a top-level module) import each other, directly or round a
longer cycle; rclpy only in the nodes and the application.
"""
from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "bha_ros"

# The application layer: what `bha` and the launch file start, and the ROS clients of the
# `bha` commands. They may import the nodes and rclpy; nothing below imports them.
APPLICATION = frozenset({
    "cli.py", "__main__.py", "subcommands",           # `bha`, its offline subcommands
    "bringup.py", "demo.py", "excite.py",            # processes, scenarios, excitation
    "ros_cli.py", "move_cli.py", "service_cli.py", "lifecycle_cli.py", "service_call.py",
})
NODES = "nodes"
# Modules that need a ROS runtime (rcl): rclpy itself and what imports it.
ROS_RUNTIME = frozenset({"rclpy", "tf2_ros", "launch_ros", "rosbag2_py"})

LAYERS = ("library", "nodes", "application")


@dataclass(frozen=True)
class Import:
    path: Path     # the importing file
    line: int
    module: str    # the absolute dotted name imported (a module, or a package's attribute)

    def where(self, root: Path) -> str:
        return f"{self.path.relative_to(root).as_posix()}:{self.line}"


def _module_name(path: Path, package: Path) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def find_imports(package: Path) -> Iterator[Import]:
    """Every import statement in every module under `package` (a package directory)."""
    for path in sorted(package.rglob("*.py")):
        name = _module_name(path, package)
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    yield Import(path, node.lineno, alias.name)
            elif isinstance(node, ast.ImportFrom):
                if node.level:  # relative: from the importing module's package up
                    base = name.split(".") if is_package else name.split(".")[:-1]
                    base = base[:len(base) - node.level + 1]
                    module = ".".join([*base, node.module] if node.module else base)
                else:
                    module = node.module or ""
                # `from pkg import sub` imports the submodule pkg.sub where there is one.
                for alias in node.names:
                    yield Import(path, node.lineno, f"{module}.{alias.name}" if module else alias.name)


def room_of_file(path: Path, package: Path) -> str:
    """The room a file is in: its sub-package's folder name, or its own file name at the top."""
    return path.relative_to(package).parts[0]


def room_of_module(module: str, package: Path) -> str | None:
    """The room of an imported dotted name inside `package`; None outside it."""
    parts = module.split(".")
    if parts[0] != package.name:
        return None
    if len(parts) == 1 or not ((package / parts[1]).is_dir() or (package / f"{parts[1]}.py").is_file()):
        return "__init__.py"   # an attribute of the package itself (e.g. __version__)
    return parts[1] if (package / parts[1]).is_dir() else f"{parts[1]}.py"


def layer(room: str, application: frozenset[str]) -> int:
    return 2 if room in application else 1 if room == NODES else 0


def upward_imports(package: Path, application: frozenset[str] = APPLICATION) -> list[str]:
    """One line per import that points to a higher layer."""
    found = []
    for imp in find_imports(package):
        source, target = room_of_file(imp.path, package), room_of_module(imp.module, package)
        if target is not None and layer(target, application) > layer(source, application):
            found.append(f"{imp.where(package.parent)} imports {imp.module}: a {LAYERS[layer(source, application)]} "
                         f"module may not import the {LAYERS[layer(target, application)]} layer ({target})")
    return found


def room_cycles(package: Path) -> list[str]:
    """One block per cycle of rooms importing each other, each import named by file:line."""
    edges: dict[str, dict[str, list[Import]]] = {}
    for imp in find_imports(package):
        source, target = room_of_file(imp.path, package), room_of_module(imp.module, package)
        if target is not None and target != source:
            edges.setdefault(source, {}).setdefault(target, []).append(imp)
    cycles, seen = [], set()
    for start in sorted(edges):
        path = _cycle_from(start, edges)
        if path and frozenset(path) not in seen:
            seen.add(frozenset(path))
            steps = [f"  {a} -> {b}: {edges[a][b][0].where(package.parent)} imports {edges[a][b][0].module}"
                     for a, b in zip(path, [*path[1:], path[0]], strict=True)]
            cycles.append(f"rooms import each other: {' -> '.join([*path, path[0]])}\n" + "\n".join(steps))
    return cycles


def _cycle_from(start: str, edges: dict[str, dict[str, list[Import]]]) -> list[str] | None:
    """The shortest cycle through `start` (breadth first), as the rooms on it, or None."""
    paths = {start: [start]}
    frontier = [start]
    while frontier:
        nxt = []
        for room in frontier:
            for target in sorted(edges.get(room, {})):
                if target == start:
                    return paths[room]
                if target not in paths:
                    paths[target] = [*paths[room], target]
                    nxt.append(target)
        frontier = nxt
    return None


def ros_runtime_imports(package: Path, application: frozenset[str] = APPLICATION) -> list[str]:
    """One line per library module's import of rclpy (or another module that needs rcl)."""
    return [f"{imp.where(package.parent)} imports {imp.module}: library code never imports a ROS runtime module "
            f"(only bha_ros/nodes/ and the application: {', '.join(sorted(application))})"
            for imp in find_imports(package)
            if imp.module.split(".")[0] in ROS_RUNTIME and layer(room_of_file(imp.path, package), application) == 0]


def test_no_import_points_up():
    found = upward_imports(PACKAGE)
    assert not found, "\n".join(found)


def test_no_two_rooms_import_each_other():
    found = room_cycles(PACKAGE)
    assert not found, "\n".join(found)


def test_library_code_never_imports_rclpy():
    found = ros_runtime_imports(PACKAGE)
    assert not found, "\n".join(found)


def test_every_application_room_exists():
    # A renamed entry point must leave the list, or the list would let in a new room unchecked.
    missing = [room for room in sorted(APPLICATION) if not (PACKAGE / room).exists()]
    assert not missing, f"APPLICATION names rooms that bha_ros/ does not have: {missing}"


def _tree(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / "pkg" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root / "pkg"


def test_checker_finds_a_cycle_an_upward_import_and_rclpy(tmp_path):
    package = _tree(tmp_path, {
        "__init__.py": "",
        "a/__init__.py": "",
        "a/x.py": "def f():\n    from pkg.b.y import g\n    return g\n",     # inside a function
        "b/__init__.py": "",
        "b/y.py": "import numpy\n\nfrom pkg.a import x\n",
        "c/__init__.py": "",
        "c/z.py": "from ..nodes import helper\n",                          # relative, upward
        "d/__init__.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import rclpy.node\n",
        "nodes/__init__.py": "",
        "nodes/helper.py": "import rclpy\n\nfrom pkg import app\n",         # a node importing the application
        "app.py": "import rclpy\n\nfrom pkg.nodes import helper\nfrom pkg.a import x\n",
    })
    app = frozenset({"app.py"})
    cycles = room_cycles(package)
    assert cycles == ["rooms import each other: a -> b -> a\n"
                      "  a -> b: pkg/a/x.py:2 imports pkg.b.y.g\n"
                      "  b -> a: pkg/b/y.py:3 imports pkg.a.x",
                      "rooms import each other: app.py -> nodes -> app.py\n"
                      "  app.py -> nodes: pkg/app.py:3 imports pkg.nodes.helper\n"
                      "  nodes -> app.py: pkg/nodes/helper.py:3 imports pkg.app"]
    up = upward_imports(package, app)
    assert up == ["pkg/c/z.py:1 imports pkg.nodes.helper: a library module may not import the nodes layer (nodes)",
                  "pkg/nodes/helper.py:3 imports pkg.app: a nodes module may not import the application layer "
                  "(app.py)"]
    ros = ros_runtime_imports(package, app)
    assert [line.split(": ")[0] for line in ros] == ["pkg/d/__init__.py:3 imports rclpy.node"]


def test_checker_passes_a_tree_whose_imports_point_down(tmp_path):
    package = _tree(tmp_path, {
        "__init__.py": "__version__ = '1'\n",
        "names.py": "",
        "a/__init__.py": "from pkg import names\nfrom pkg import __version__\n",
        "b/__init__.py": "from pkg.a import names\n",
        "nodes/n.py": "import rclpy\n\nfrom pkg.b import names\n",
        "app.py": "import rclpy\n\nfrom pkg.nodes import n\n",
    })
    app = frozenset({"app.py"})
    assert room_cycles(package) == [] and upward_imports(package, app) == [] and ros_runtime_imports(package, app) == []
