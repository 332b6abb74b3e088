#!/usr/bin/env bash
# scripts/setup.sh - build the development environment in .venv (called by `make setup`).
#
#   1. check for a C/C++ compiler and a usable Python (cmake and ninja come from PyPI)
#   2. create .venv with `python3 -m venv`
#   3. install the pinned build tools      (requirements/build.txt)
#   4. install ROS 2 Jazzy from PyPI wheels (requirements/ros.txt)
#   5. install the Python dependencies      (requirements/dev.txt)
#   6. build msg_defs/ (hump_predictor_msgs) with cmake + ninja and install it into .venv
#   7. install hump_predictor itself, editable (console scripts land in .venv/bin)
#   8. Debian's chromium for the browser tests (test/browser), with apt-get when run as root
#
# Every step writes its stamp (.venv/.hump_stamp_<step>, holding a hash of the step's inputs)
# only after it succeeded, and is skipped while that hash is unchanged, so a no-op run
# takes about a second. .venv/.hump_setup_ok is written only at the very end of a fully
# successful run. A .venv without its creation stamp (half-built, or made by something
# else) is removed and recreated.
#
# Environment: PYTHON (base interpreter, default python3), HUMP_VENV (default <repo>/.venv).

set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
VENV="${HUMP_VENV:-$ROOT/.venv}"
MSG_SRC="$ROOT/msg_defs"
MSG_BUILD="$ROOT/build/msg_defs"
REQ="$ROOT/requirements"
OK_STAMP="$VENV/.hump_setup_ok"
CREATED_STAMP="$VENV/.hump_venv_created"

STEP="start"
say() { printf '[setup] %s\n' "$*"; }
die() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }
on_error() {
    local rc=$?
    printf '\n[setup] ERROR: step "%s" failed (exit code %s); see the output above.\n' \
        "$STEP" "$rc" >&2
    printf '[setup] Steps that completed are kept; fix the problem and run `make setup` again.\n' >&2
    exit "$rc"
}
trap on_error ERR

# A sourced real ROS 2 (or another venv) must not leak into the build: its Python path,
# prefix paths and library path would be mixed with the wheels' ones.
unset PYTHONPATH AMENT_PREFIX_PATH CMAKE_PREFIX_PATH COLCON_PREFIX_PATH LD_LIBRARY_PATH \
    _ROS_WHEELS_BOOTSTRAP_COMPLETE VIRTUAL_ENV PYTHONHOME 2>/dev/null || true
export PIP_DISABLE_PIP_VERSION_CHECK=1

sha() { sha256sum | cut -d' ' -f1; }
hash_files() { cat "$@" | sha; }
# Hash of a directory tree: relative paths and contents, in a stable order.
hash_tree() {
    (cd "$1" && find . -type f -print0 | LC_ALL=C sort -z | xargs -0 sha256sum) | sha
}
stamp_is() { [[ -f "$VENV/.hump_stamp_$1" && "$(cat "$VENV/.hump_stamp_$1")" == "$2" ]]; }
stamp_write() { printf '%s\n' "$2" > "$VENV/.hump_stamp_$1"; }
stamp_clear() { rm -f "$VENV/.hump_stamp_$1"; }
# pip, quiet; this machine's pip config names local index folders that may be missing, and
# pip warns about each of them once per package: drop only those lines.
PIP_NOISE="^WARNING: Location '.*' is ignored: it is neither a file nor a directory\.\$"
pip_install() {
    { "$VENV/bin/python" -m pip install --quiet "$@" 2>&1 1>&3 |
        { grep -v -- "$PIP_NOISE" || true; } >&2; } 3>&1
}

rm -f "$OK_STAMP"

# ---------------------------------------------------------------- 1. prerequisites
STEP="check prerequisites"
find_tool() { for t in "$@"; do if command -v "$t" >/dev/null 2>&1; then echo "$t"; return 0; fi; done; return 1; }
missing=()
if [[ -n "${CC:-}" ]]; then
    command -v "${CC%% *}" >/dev/null 2>&1 || missing+=("C compiler CC=$CC (not found)")
else
    CC="$(find_tool cc gcc clang)" || missing+=("C compiler (looked for cc, gcc, clang)")
fi
if [[ -n "${CXX:-}" ]]; then
    command -v "${CXX%% *}" >/dev/null 2>&1 || missing+=("C++ compiler CXX=$CXX (not found)")
else
    CXX="$(find_tool c++ g++ clang++)" || missing+=("C++ compiler (looked for c++, g++, clang++)")
fi
if ((${#missing[@]})); then
    for m in "${missing[@]}"; do printf '[setup] ERROR: missing %s\n' "$m" >&2; done
    die "install a C/C++ compiler first, e.g. on Debian/Ubuntu: apt-get install build-essential"
fi
export CC CXX
command -v "$PYTHON" >/dev/null 2>&1 || die "Python interpreter '$PYTHON' not found (set PYTHON=...)"
"$PYTHON" - <<'EOF' || die "the Python at '$PYTHON' cannot be used (see the message above)"
import os, sys, sysconfig
if sys.version_info < (3, 10):
    sys.exit(f"Python >= 3.10 is needed, this is {sys.version.split()[0]}")
try:
    import venv, ensurepip  # noqa: F401
except ImportError:
    sys.exit("the venv/ensurepip modules are missing (Debian/Ubuntu: apt-get install python3-venv)")
inc = sysconfig.get_paths()["include"]
if not os.path.exists(os.path.join(inc, "Python.h")):
    sys.exit(f"Python.h not found in {inc} (Debian/Ubuntu: apt-get install python3-dev)")
if sys.version_info[:2] != (3, 11):
    print(f"[setup] note: tested with Python 3.11; this is {sys.version.split()[0]}")
EOF

# ---------------------------------------------------------------- 2. venv
STEP="create .venv"
PY_ID="$("$PYTHON" -c 'import sys; print(sys.version.split()[0], sys.base_prefix)')"
if [[ -e "$VENV" ]]; then
    if [[ ! -f "$CREATED_STAMP" ]]; then
        say "$VENV exists but has no creation stamp (half-built or not made by this script):"
        say "removing it and creating it anew."
        rm -rf "$VENV"
    elif [[ "$(cat "$CREATED_STAMP")" != "$PY_ID" ]]; then
        say "$VENV was made with another Python ($(cat "$CREATED_STAMP")), now: $PY_ID;"
        say "removing it and creating it anew."
        rm -rf "$VENV"
    fi
fi
if [[ ! -e "$VENV" ]]; then
    say "creating $VENV with $PYTHON ($PY_ID)"
    "$PYTHON" -m venv "$VENV"
    printf '%s\n' "$PY_ID" > "$CREATED_STAMP"
fi

changed=0
# ---------------------------------------------------------------- 3. build tools
STEP="install build tools (requirements/build.txt)"
h_build="$(hash_files "$REQ/build.txt")"
if ! stamp_is build "$h_build"; then
    stamp_clear build
    say "installing pinned pip, setuptools, cmake, ninja"
    pip_install -r "$REQ/build.txt"
    stamp_write build "$h_build"
    changed=1
fi

# ---------------------------------------------------------------- 4. ROS 2 Jazzy wheels
STEP="install ROS 2 Jazzy wheels (requirements/ros.txt)"
h_ros="$(hash_files "$REQ/ros.txt")"
if ! stamp_is ros "$h_ros"; then
    stamp_clear ros
    say "installing ROS 2 Jazzy from PyPI wheels (ros-jazzy-*, pinned)"
    pip_install -r "$REQ/ros.txt"
    stamp_write ros "$h_ros"
    changed=1
fi

# ---------------------------------------------------------------- 5. Python deps
STEP="install Python dependencies (requirements/dev.txt)"
h_dev="$(hash_files "$REQ/dev.txt" "$REQ/ros.txt")"
if ! stamp_is dev "$h_dev"; then
    stamp_clear dev
    say "installing pinned Python dependencies"
    (cd "$REQ" && pip_install -r dev.txt)   # dev.txt refers to ros.txt relatively (-c)
    stamp_write dev "$h_dev"
    changed=1
fi

# ---------------------------------------------------------------- 6. hump_predictor_msgs
STEP="build hump_predictor_msgs (msg_defs/)"
h_msgs="$(printf '%s %s %s' "$(hash_tree "$MSG_SRC")" "$h_ros" "$h_build" | sha)"
if ! stamp_is msgs "$h_msgs"; then
    stamp_clear msgs
    say "building hump_predictor_msgs with cmake + ninja (log: build/msg_defs.log)"
    start=$SECONDS
    # Remove what the previous build installed, so a deleted .msg leaves nothing behind.
    if [[ -f "$VENV/.hump_msgs_manifest" ]]; then
        while IFS= read -r f; do rm -f -- "$f"; done < "$VENV/.hump_msgs_manifest"
        rm -f "$VENV/.hump_msgs_manifest"
    fi
    rm -rf "$MSG_BUILD"
    mkdir -p "$MSG_BUILD"
    log="$ROOT/build/msg_defs.log"
    if ! {
        "$VENV/bin/cmake" -S "$MSG_SRC" -B "$MSG_BUILD" -G Ninja \
            -DCMAKE_MAKE_PROGRAM="$VENV/bin/ninja" \
            -DCMAKE_PREFIX_PATH="$VENV" \
            -DCMAKE_INSTALL_PREFIX="$VENV" \
            -DPython3_EXECUTABLE="$VENV/bin/python" \
            -DBUILD_TESTING=OFF &&
        "$VENV/bin/cmake" --build "$MSG_BUILD" &&
        "$VENV/bin/cmake" --install "$MSG_BUILD"
    } > "$log" 2>&1; then
        tail -n 60 "$log" >&2
        false   # -> on_error
    fi
    cp "$MSG_BUILD/install_manifest.txt" "$VENV/.hump_msgs_manifest"
    stamp_write msgs "$h_msgs"
    say "hump_predictor_msgs built and installed in $((SECONDS - start)) s"
    changed=1
fi

# ---------------------------------------------------------------- 7. hump_predictor (editable)
STEP="install hump_predictor (editable)"
# the compiled loops are built here too: their C source is part of the hash
h_pkg="$(printf '%s %s' "$(hash_files "$ROOT/setup.py" "$ROOT/setup.cfg" "$ROOT/package.xml" \
    "$ROOT/hump_predictor/physics/_kernels.c")" "$h_build" | sha)"
if ! stamp_is editable "$h_pkg"; then
    stamp_clear editable
    say "installing hump_predictor in editable mode"
    # PYTHONWARNINGS: setuptools' generic "Editable installation" banner is no news here.
    (cd "$ROOT" && PYTHONWARNINGS=ignore pip_install --no-deps --no-build-isolation -e .)
    stamp_write editable "$h_pkg"
    changed=1
fi

# ---------------------------------------------------------------- 8. chromium (browser tests)
# The dashboard's tests drive Debian's Chromium with Playwright (a downloaded browser build
# cannot be fetched here). Only the browser tests need it: without root, say so and go on;
# those tests then fail naming the missing executable.
STEP="install Debian's chromium"
CHROMIUM="${HUMP_CHROMIUM:-/usr/bin/chromium}"
if [[ ! -x "$CHROMIUM" ]]; then
    if [[ "$(id -u)" == 0 ]] && command -v apt-get >/dev/null; then
        say "installing Debian's chromium for the browser tests (apt-get)"
        DEBIAN_FRONTEND=noninteractive apt-get update -qq >/dev/null
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
    else
        say "WARNING: $CHROMIUM is missing and this is not root: the browser tests need it"
        say "         (sudo apt-get install chromium, or HUMP_CHROMIUM=/path/to/chromium)"
    fi
fi

# ---------------------------------------------------------------- check
if ((changed)); then
    STEP="check the environment"
    (cd "$VENV" && "$VENV/bin/python" -c '
import rclpy, numpy, scipy, yaml, hump_predictor
from hump_predictor_msgs.msg import ReleaseEvent, SpeedEnvelope, SpeedMeasurement, WindObservation
') || die "the new environment does not import rclpy / hump_predictor_msgs / hump_predictor"
    for exe in hump-predictor hump_predictor_node; do
        [[ -x "$VENV/bin/$exe" ]] || die "console script $VENV/bin/$exe is missing"
    done
fi

touch "$OK_STAMP"
if ((changed)); then say "setup complete: $VENV"; else say "up to date: $VENV"; fi
