"""Rewrite the CMake files of the ROS 2 wheels so they name this venv's Python.

The wheels were built against /opt/python/cp311-cp311; their exported CMake config files
keep that builder's include directories, which do not exist here. Idempotent.
"""
import sys
import sysconfig
from pathlib import Path

import numpy

BUILDER_PY_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
BUILDER_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def main(venv: Path) -> int:
    replacements = {
        BUILDER_PY_INCLUDE: sysconfig.get_paths()["include"],
        BUILDER_NUMPY_INCLUDE: numpy.get_include(),
    }
    changed = 0
    for path in sorted((venv / "share").glob("*/cmake/*.cmake")):
        text = path.read_text()
        new = text
        for old, repl in replacements.items():
            new = new.replace(old, repl)
        if new != text:
            path.write_text(new)
            changed += 1
    print(f"[setup] CMake files rewritten: {changed}")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
