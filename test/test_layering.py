"""Imports point down (docs/architecture.md, "Layers"), checked on the source with ast.

Every import counts: module level, inside functions, under `if TYPE_CHECKING:`. Four
layers, bottom-up: the foundation (the top-level modules in FOUNDATION), the library (every
other sub-package and top-level module), the nodes (bha_ros/nodes/), the application (the
entry points in APPLICATION). An import may point to its own layer or one below, never up;
no two rooms (a sub-package, or a top-level module) import each other, directly or round a
longer cycle; rclpy only in the nodes and the application, argparse only in the application,
matplotlib not in model/.
"""
from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "bha_ros"

# The foundation: what every layer may import; it imports nothing above it.
FOUNDATION = frozenset({"__init__.py", "names.py", "snapshot.py", "share.py", "errors.py", "units.py",
                        "config_file.py", "paths.py"})
NODES = "nodes"
# The application layer: what `bha` and the launch file start, the ROS clients of the `bha`
# commands and their shared options. They may import the nodes and rclpy; nothing below does.
APPLICATION = frozenset({
    "cli.py", "__main__.py", "subcommands", "cli_args.py",  # `bha`, its subcommands, their options
    "bringup.py", "demo.py", "excite.py",                   # processes, scenarios, excitation
    "gateway_watchdog.py",                                  # the executable of supervision/deadman.py
    "ros_cli.py", "move_cli.py", "end_effector_cli.py", "service_cli.py", "lifecycle_cli.py", "service_call.py",
})
LAYERS = ("foundation", "library", "nodes", "application")

# Third-party modules allowed only from a layer up (index into LAYERS):
# rclpy and what imports it need a ROS runtime (rcl); command-line parsing is the application's.
LOWEST_LAYER = {"rclpy": 2, "tf2_ros": 2, "launch_ros": 2, "rosbag2_py": 2, "argparse": 3}
# Rooms that hold numerics only, and the third-party modules they may not import: figures are
# drawn in analysis/.
NUMERICS_ONLY = {"model": frozenset({"matplotlib"})}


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


def layer(room: str, application: frozenset[str], foundation: frozenset[str]) -> int:
    """Index into LAYERS of a room."""
    if room in application:
        return 3
    return 2 if room == NODES else 0 if room in foundation else 1


def upward_imports(package: Path, application: frozenset[str] = APPLICATION,
                   foundation: frozenset[str] = FOUNDATION) -> list[str]:
    """One line per import that points to a higher layer."""
    found = []
    for imp in find_imports(package):
        source, target = room_of_file(imp.path, package), room_of_module(imp.module, package)
        if target is None:
            continue
        low, high = layer(source, application, foundation), layer(target, application, foundation)
        if high > low:
            found.append(f"{imp.where(package.parent)} imports {imp.module}: a {LAYERS[low]} module may not "
                         f"import the {LAYERS[high]} layer ({target})")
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


def misplaced_imports(package: Path, application: frozenset[str] = APPLICATION,
                      foundation: frozenset[str] = FOUNDATION) -> list[str]:
    """One line per import of a module of LOWEST_LAYER below its layer (rclpy in the library...)
    or of a module a NUMERICS_ONLY room may not import."""
    found = []
    for imp in find_imports(package):
        top = imp.module.split(".")[0]
        here = layer(room_of_file(imp.path, package), application, foundation)
        room = room_of_file(imp.path, package)
        if top in LOWEST_LAYER and here < LOWEST_LAYER[top]:
            allowed = LAYERS[LOWEST_LAYER[top]:]
            found.append(f"{imp.where(package.parent)} imports {imp.module}: {top} only in the "
                         f"{' and '.join(allowed)} layer{'s' * (len(allowed) > 1)}, not in the {LAYERS[here]}")
        elif top in NUMERICS_ONLY.get(room, ()):
            found.append(f"{imp.where(package.parent)} imports {imp.module}: {room}/ holds numerics only "
                         f"(figures are drawn in analysis/)")
    return found


def test_no_import_points_up():
    found = upward_imports(PACKAGE)
    assert not found, "\n".join(found)


def test_no_two_rooms_import_each_other():
    found = room_cycles(PACKAGE)
    assert not found, "\n".join(found)


def test_rclpy_and_argparse_only_where_they_belong():
    found = misplaced_imports(PACKAGE)
    assert not found, "\n".join(found)


def test_every_named_room_exists():
    # A renamed module must leave the lists, or they would let a new room of that name in unchecked.
    missing = [room for room in sorted(APPLICATION | FOUNDATION) if not (PACKAGE / room).exists()]
    assert not missing, f"APPLICATION or FOUNDATION names rooms that bha_ros/ does not have: {missing}"


def _tree(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / "pkg" / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root / "pkg"


APP, BASE = frozenset({"app.py"}), frozenset({"__init__.py", "base.py"})


def test_checker_finds_cycles_upward_and_misplaced_imports(tmp_path):
    package = _tree(tmp_path, {
        "__init__.py": "",
        "base.py": "import argparse\n\nfrom pkg.a.x import f\n",           # foundation -> library
        "a/__init__.py": "",
        "a/x.py": "def f():\n    from pkg.b.y import g\n    return g\n",     # inside a function
        "b/__init__.py": "",
        "b/y.py": "import numpy\n\nfrom pkg.a import x\n",
        "c/__init__.py": "",
        "c/z.py": "from ..nodes import helper\n",                          # relative, upward
        "d/__init__.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import rclpy.node\n",
        "model/plot.py": "def draw():\n    from matplotlib import pyplot\n    return pyplot\n",
        "nodes/__init__.py": "",
        "nodes/helper.py": "import rclpy\n\nfrom pkg import app\n",         # a node importing the application
        "app.py": "import argparse\n\nimport rclpy\n\nfrom pkg.nodes import helper\nfrom pkg.a import x\n",
    })
    assert room_cycles(package) == [
        "rooms import each other: a -> b -> a\n"
        "  a -> b: pkg/a/x.py:2 imports pkg.b.y.g\n"
        "  b -> a: pkg/b/y.py:3 imports pkg.a.x",
        "rooms import each other: app.py -> nodes -> app.py\n"
        "  app.py -> nodes: pkg/app.py:5 imports pkg.nodes.helper\n"
        "  nodes -> app.py: pkg/nodes/helper.py:3 imports pkg.app"]
    assert upward_imports(package, APP, BASE) == [
        "pkg/base.py:3 imports pkg.a.x.f: a foundation module may not import the library layer (a)",
        "pkg/c/z.py:1 imports pkg.nodes.helper: a library module may not import the nodes layer (nodes)",
        "pkg/nodes/helper.py:3 imports pkg.app: a nodes module may not import the application layer (app.py)"]
    assert misplaced_imports(package, APP, BASE) == [
        "pkg/base.py:1 imports argparse: argparse only in the application layer, not in the foundation",
        "pkg/d/__init__.py:3 imports rclpy.node: rclpy only in the nodes and application layers, not in the library",
        "pkg/model/plot.py:2 imports matplotlib.pyplot: model/ holds numerics only (figures are drawn in analysis/)"]


def test_checker_passes_a_tree_whose_imports_point_down(tmp_path):
    package = _tree(tmp_path, {
        "__init__.py": "__version__ = '1'\n",
        "base.py": "from pkg import __version__\n",
        "a/__init__.py": "from pkg import base\nfrom pkg import __version__\n",
        "b/__init__.py": "from pkg.a import base\n",
        "analysis/fig.py": "import matplotlib\n",
        "nodes/n.py": "import rclpy\n\nfrom pkg.b import base\n",
        "app.py": "import argparse\n\nimport rclpy\n\nfrom pkg.nodes import n\n",
    })
    assert room_cycles(package) == []
    assert upward_imports(package, APP, BASE) == [] and misplaced_imports(package, APP, BASE) == []
