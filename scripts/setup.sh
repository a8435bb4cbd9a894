#!/usr/bin/env bash
# One-shot, idempotent set-up: checks prerequisites, creates .venv with the pinned
# requirements (ROS 2 Kilted from PyPI wheels), fixes the wheels' CMake paths and
# colcon-builds bha_msgs and bha_ros into install/. A second run with nothing changed
# only compares hashes.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
VENV=$ROOT/.venv
PY=${PYTHON:-python3.11}

say() { printf '[setup] %s\n' "$*"; }
die() { printf '[setup] error: %s\n' "$*" >&2; exit 1; }

# --- prerequisites ------------------------------------------------------------------
command -v "$PY" >/dev/null || PY=python3
command -v "$PY" >/dev/null || die "Python 3.11 not found (Debian/Ubuntu: apt install python3.11 python3.11-venv python3.11-dev)"
"$PY" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' \
  || die "$PY is $("$PY" -V 2>&1); the ROS 2 Kilted wheels need CPython 3.11"
"$PY" -c 'import venv, sysconfig, os; assert os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h"))' 2>/dev/null \
  || die "Python 3.11 headers or venv missing (apt install python3.11-venv python3.11-dev)"
command -v cmake >/dev/null || die "cmake not found (apt install cmake; version 3.22 or newer)"
cmake_ver=$(cmake --version | head -1 | awk '{print $3}')
"$PY" - "$cmake_ver" <<'PYEOF' || die "cmake $cmake_ver is too old: 3.22 or newer needed"
import sys
v = tuple(int(x) for x in sys.argv[1].split(".")[:2])
sys.exit(v < (3, 22))
PYEOF
command -v cc >/dev/null && command -v c++ >/dev/null || die "C/C++ compiler not found (apt install build-essential)"

hash_of() { cat "$@" 2>/dev/null | sha256sum | cut -c1-16; }

# --- virtual environment -----------------------------------------------------------------
req_hash=$(hash_of requirements.txt)
if [ ! -x "$VENV/bin/python" ]; then
  say "creating $VENV"
  "$PY" -m venv "$VENV"
fi
# Every pinned wheel is kept in a wheelhouse outside the checkout, so that once this machine
# has set up with PyPI reachable, fresh clones set up with no network at all (an air-gapped
# lab PC, CI inside a network namespace) and without an index query per package.
WHEELS=${BHA_WHEELHOUSE:-${XDG_CACHE_HOME:-$HOME/.cache}/bha_ros/wheels}
wheels_complete=$WHEELS/.complete-$req_hash
pip_q() { "$VENV/bin/python" -m pip --disable-pip-version-check "$@"; }
if [ "$(cat "$VENV/.requirements-hash" 2>/dev/null)" != "$req_hash" ]; then
  if [ -f "$wheels_complete" ]; then
    say "installing pinned requirements from $WHEELS (offline, about a minute)"
    pip_q install --quiet --no-index --find-links "$WHEELS" -r requirements.txt
  else
    say "installing pinned requirements from PyPI (first run: about a minute)"
    pip_q install --quiet -r requirements.txt
  fi
  echo "$req_hash" > "$VENV/.requirements-hash"
  rm -f "$VENV/.cmake-fixed"
fi
if [ ! -f "$wheels_complete" ]; then
  say "keeping every pinned wheel in $WHEELS (for offline set-ups; about 200 MB)"
  mkdir -p "$WHEELS"
  if pip_q wheel --quiet --retries 0 --no-deps -r requirements.txt -w "$WHEELS" > "$VENV/.wheelhouse.log" 2>&1; then
    touch "$wheels_complete"
  else
    say "warning: could not fill $WHEELS (see $VENV/.wheelhouse.log); set-up still needs PyPI next time"
  fi
fi

# --- bha_ros itself in the venv, editable -------------------------------------------------
# As an ordinary Python package (PEP 660 editable wheel): its console scripts, `bha` among
# them, go to .venv/bin, on PATH once the venv is active. setup.cfg's lib/bha_ros script
# directory is the ROS layout, for colcon's build into install/ (where `ros2 run` and
# `bha bringup` look the nodes up); the legacy `setup.py develop` that pip would otherwise
# run reads it too and hid `bha` in .venv/lib/bha_ros.
pkg_hash=$(hash_of setup.py setup.cfg package.xml)  # package.xml: the version
if [ "$(cat "$VENV/.package-hash" 2>/dev/null)" != "$pkg_hash" ] || [ ! -x "$VENV/bin/bha" ]; then
  say "installing bha_ros into the venv (editable)"
  pip_q install --quiet --no-deps --no-build-isolation --use-pep517 -e . > "$VENV/.package-install.log" 2>&1 \
    || { cat "$VENV/.package-install.log" >&2; die "pip install -e . failed"; }
  echo "$pkg_hash" > "$VENV/.package-hash"
fi

# --- CMake path fix: the wheels' exported CMake files name the wheel builder's Python ----------
if [ ! -f "$VENV/.cmake-fixed" ]; then
  say "pointing the wheels' CMake files at this venv's Python"
  "$VENV/bin/python" scripts/fix_cmake_paths.py "$VENV"
  touch "$VENV/.cmake-fixed"
fi

# --- colcon build ------------------------------------------------------------------------
src_hash=$( { find msg_defs -type f | sort | xargs cat; cat package.xml setup.py setup.cfg; ls config launch rviz foxglove rosdep 2>/dev/null; } | sha256sum | cut -c1-16)
if [ "$(cat install/.source-hash 2>/dev/null)" != "$src_hash" ]; then
  # The repository root is the bha_ros package and colcon does not crawl into a package, so
  # every package is named by its path. The stand-ins tf2_msgs (only TFMessage, for /tf),
  # control_msgs (only GripperCommand) and robotino_msgs (the vendor's three Compact BHA
  # interfaces) are built only when the prefix we build against has none: no PyPI wheel
  # carries them, a ROS install (or the vendor's workspace) does.
  base_paths=(. msg_defs/bha_msgs)
  built="bha_msgs, bha_ros"
  for stand_in in tf2_msgs control_msgs robotino_msgs; do
    if [ -e "$VENV/share/ament_index/resource_index/packages/$stand_in" ]; then
      built+="; $stand_in installed"
    else
      base_paths+=("msg_defs/$stand_in")
      built+=", $stand_in (stand-in)"
    fi
  done
  say "colcon build ($built)"
  mkdir -p log
  (
    export AMENT_PREFIX_PATH=$VENV CMAKE_PREFIX_PATH=$VENV PATH=$VENV/bin:$PATH
    "$VENV/bin/colcon" --log-base log build --base-paths "${base_paths[@]}" --symlink-install \
      --event-handlers console_cohesion- status- summary+ \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF
  ) > log/colcon-build.txt 2>&1 || { tail -40 log/colcon-build.txt >&2; die "colcon build failed (full log: log/colcon-build.txt)"; }
  echo "$src_hash" > install/.source-hash
fi
# --- numba cache of the full model's kernels (compiled once here, not by every process) --
# the kernels and the modules defining the named tuples they take (their types are compiled in)
kernel_hash=$(hash_of bha_ros/model/full/model.py bha_ros/model/banded.py bha_ros/model/paper_kernel.py bha_ros/model/full/kernel.py bha_ros/model/full/element_kernel.py bha_ros/model/full/structure.py bha_ros/model/full/dynamics.py bha_ros/model/full/corotational.py bha_ros/identify/simulate.py requirements.txt)
stamp=bha_ros/model/full/__pycache__/.warm-$kernel_hash
if [ ! -f "$stamp" ]; then
  say "compiling the full model's kernels (first run: about 40 s)"
  # an old cache index may name types that no longer exist (numba unpickles it before it
  # checks the source's stamp): start from an empty cache
  rm -f bha_ros/model/__pycache__/*.nb[ic] bha_ros/model/full/__pycache__/*.nb[ic] bha_ros/identify/__pycache__/*.nb[ic]
  "$VENV/bin/python" scripts/warm_kernels.py
  touch "$stamp"
fi
say "ready: . scripts/env.sh to use it in a shell"
