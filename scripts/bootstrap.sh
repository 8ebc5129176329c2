#!/usr/bin/env bash
# Idempotent bootstrap: builds everything the project needs, from nothing, into .venv/.
#
#   1. .venv/ with Python 3.11                      (only if missing or broken)
#   2. pip install -r requirements.txt              (only when requirements.txt changed)
#   3. rewrite the wheel build machine's paths in .venv/share/**/*.cmake
#   4. cmake build + install of tire_enveloping_msgs into .venv/
#                                                   (only when the message package changed)
#   5. pip install -e . --no-deps                   (only when setup.py & co. changed)
#   6. compile the numba kernels into their cache    (only when a kernel changed)
#   7. chromium + chromium-driver with apt-get      (only when missing; as root)
#
# Each step keeps a stamp in .venv/ holding a hash of its inputs, so a second run with
# nothing changed only hashes a few files. Run it as `make setup`.
#
# No environment variables are needed afterwards: plain .venv/bin/python and the console
# scripts in .venv/bin/ import rclpy and tire_enveloping_msgs and talk DDS as they are.
# Why: the ros-wheels-bootstrapper wheel (a dependency of ros-jazzy-rclpy) ships a .pth
# file that re-executes the interpreter once at start-up with LD_LIBRARY_PATH set to
# .venv/lib plus the wheels' bundled ros_*.libs folders. Our generated typesupport
# libraries are installed into .venv/lib (CMAKE_INSTALL_PREFIX=.venv), so they are found
# the same way; the generated Python package lands in .venv/lib/python3.11/site-packages,
# which is on sys.path already. rclpy finds rmw_fastrtps_cpp without AMENT_PREFIX_PATH.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

VENV="$ROOT/.venv"
VPY="$VENV/bin/python"
SITE="$VENV/lib/python3.11/site-packages"
REQ="$ROOT/requirements.txt"
MSGS_SRC="$ROOT/tire_enveloping_msgs"
MSGS_BUILD="$ROOT/build/tire_enveloping_msgs"

say() { printf 'setup: %s\n' "$*"; }
die() { printf 'setup: error: %s\n' "$*" >&2; exit 1; }

# pip without the warnings this machine's pip configuration prints for every package
# missing from one of its extra local indexes; pip's own exit status is kept.
pip_q() {
    "$VPY" -m pip --disable-pip-version-check -q "$@" 2>&1 \
        | { grep -v 'is ignored: it is neither a file nor a directory' || true; }
}

# Hash of file names and contents (names relative to the repo root).
hash_files() { sha256sum -- "$@" | sha256sum | cut -d' ' -f1; }
stamp_ok() { [ -f "$1" ] && [ "$(cat "$1")" = "$2" ]; }

# One bootstrap at a time (e.g. `make -j test demo`).
mkdir -p "$ROOT/build"
if command -v flock >/dev/null 2>&1; then
    exec 9>"$ROOT/build/.bootstrap.lock"
    flock 9
fi

# --- 1. the venv ------------------------------------------------------------------------
is_py311() { [ -n "$1" ] && [ -x "$1" ] && "$1" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))' >/dev/null 2>&1; }

find_python() {
    local c
    # The newest pyenv 3.11.x first, then whatever is on PATH.
    for c in $(ls -d "${PYENV_ROOT:-/root/.pyenv}"/versions/3.11*/bin/python3.11 2>/dev/null | sort -V -r) \
             "$(command -v python3.11 || true)" "$(command -v python3 || true)"; do
        if is_py311 "$c"; then printf '%s\n' "$c"; return 0; fi
    done
    return 1
}

if ! is_py311 "$VPY"; then
    [ -e "$VENV" ] && { say "removing broken .venv"; rm -rf "$VENV"; }
    PY="$(find_python)" || die "Python 3.11 not found (looked in ${PYENV_ROOT:-/root/.pyenv}/versions and on PATH)"
    say "creating .venv with $PY"
    "$PY" -m venv "$VENV"
fi

# --- 2. requirements ----------------------------------------------------------------------
REQ_HASH="$(hash_files requirements.txt)"
changed=0
if ! stamp_ok "$VENV/.stamp-requirements" "$REQ_HASH"; then
    say "installing requirements.txt into .venv (a few minutes the first time)"
    pip_q install -r "$REQ"
    echo "$REQ_HASH" > "$VENV/.stamp-requirements"
    changed=1
fi

# --- 3. cmake paths of the wheel build machine --------------------------------------------
# The ROS wheels were built under /opt/python/cp311-cp311; their exported
# *__rosidl_generator_pyExport.cmake files name that interpreter's include dirs, which
# do not exist here, and the message build fails on them. Point them at this Python's
# include dir and the venv's numpy. Cheap when already done (grep finds nothing).
OLD_PYINC=/opt/python/cp311-cp311/include/python3.11
OLD_NPINC=/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include
mapfile -d '' stale < <(grep -rlZ --include='*.cmake' -e "$OLD_PYINC" -e "$OLD_NPINC" "$VENV/share" 2>/dev/null || true)
if [ "${#stale[@]}" -gt 0 ]; then
    PYINC="$("$VPY" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
    NPINC="$("$VPY" -c 'import numpy; print(numpy.get_include())')"
    [ -f "$PYINC/Python.h" ] || die "Python.h not found in $PYINC (install the Python 3.11 headers)"
    say "rewriting build-machine paths in ${#stale[@]} cmake files"
    sed -i -e "s#$OLD_PYINC#$PYINC#g" -e "s#$OLD_NPINC#$NPINC#g" "${stale[@]}"
fi

# AMENT_PREFIX_PATH is not needed by rclpy or the messages (see the top), but
# ament_index_python (get_package_share_directory & co.) raises without it. This .pth
# puts the venv on it at interpreter start-up, for every venv Python and console script.
PTH="$SITE/tire_enveloping_ament_prefix.pth"
PTH_LINE="import os, sys; p = os.environ.get('AMENT_PREFIX_PATH', ''); sys.prefix in p.split(os.pathsep) or os.environ.__setitem__('AMENT_PREFIX_PATH', os.pathsep.join(filter(None, [sys.prefix, p])))"
if [ ! -f "$PTH" ] || [ "$(cat "$PTH")" != "$PTH_LINE" ]; then
    printf '%s\n' "$PTH_LINE" > "$PTH"
fi

# --- 4. tire_enveloping_msgs --------------------------------------------------------------
need_tool() {
    local missing=()
    command -v cmake >/dev/null 2>&1 || missing+=(cmake)
    command -v make >/dev/null 2>&1 || missing+=(make)
    command -v c++ >/dev/null 2>&1 || missing+=(g++)
    command -v cc >/dev/null 2>&1 || missing+=(gcc)
    [ "${#missing[@]}" -eq 0 ] && return 0
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        say "installing ${missing[*]} with apt-get"
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
    else
        die "missing build tools: ${missing[*]}"
    fi
}

MSGS_HASH="$( (hash_files tire_enveloping_msgs/CMakeLists.txt tire_enveloping_msgs/package.xml \
                         tire_enveloping_msgs/msg/*.msg scripts/bootstrap.sh; echo "$REQ_HASH") | sha256sum | cut -d' ' -f1)"
if ! stamp_ok "$VENV/.stamp-msgs" "$MSGS_HASH" || [ ! -f "$SITE/tire_enveloping_msgs/msg/__init__.py" ]; then
    need_tool
    say "building tire_enveloping_msgs (cmake, build/tire_enveloping_msgs)"
    # Remove what a previous build installed, so a deleted message leaves nothing behind.
    if [ -f "$MSGS_BUILD/install_manifest.txt" ]; then
        grep "^$VENV/" "$MSGS_BUILD/install_manifest.txt" | tr '\n' '\0' | xargs -0 rm -f --
    fi
    rm -rf "$MSGS_BUILD"
    mkdir -p "$MSGS_BUILD"
    log="$MSGS_BUILD/build.log"
    if ! { cmake -S "$MSGS_SRC" -B "$MSGS_BUILD" \
               -DCMAKE_PREFIX_PATH="$VENV" -DCMAKE_INSTALL_PREFIX="$VENV" \
               -DPython3_EXECUTABLE="$VPY" -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
           && make -C "$MSGS_BUILD" -j"$(nproc)" install; } >"$log" 2>&1; then
        tail -n 40 "$log" >&2
        die "building tire_enveloping_msgs failed; full log: $log"
    fi
    echo "$MSGS_HASH" > "$VENV/.stamp-msgs"
    changed=1
fi

# --- 5. the project itself, editable ------------------------------------------------------
# Besides setup.py & co., the hash covers the list of top-level packages: the editable
# finder maps the top-level packages found at install time, so a new one needs a reinstall.
SELF_HASH="$( (hash_files setup.py setup.cfg package.xml; ls -d -- */__init__.py 2>/dev/null || true; echo "$REQ_HASH") | sha256sum | cut -d' ' -f1)"
if ! stamp_ok "$VENV/.stamp-editable" "$SELF_HASH" || [ ! -x "$VENV/bin/tire-enveloping" ]; then
    say "installing tire_enveloping (pip install -e .)"
    # --no-build-isolation: build with the venv's pinned setuptools instead of fetching one.
    pip_q install --no-deps --no-build-isolation -e "$ROOT"
    echo "$SELF_HASH" > "$VENV/.stamp-editable"
    changed=1
fi

# --- 6. the compiled kernels --------------------------------------------------------------
# numba compiles the model's hot paths (tire_enveloping/model/kernels/) on first use and caches
# them beside their sources; compiling here keeps that minute out of the first node start or
# test. Redone when a kernel's source changes.
KERNEL_HASH="$( (hash_files tire_enveloping/model/kernels/*.py tire_enveloping/warm_kernels.py; echo "$REQ_HASH") | sha256sum | cut -d' ' -f1)"
if ! stamp_ok "$VENV/.stamp-kernels" "$KERNEL_HASH"; then
    say "compiling the model's kernels (numba cache)"
    "$VPY" -m tire_enveloping.warm_kernels || die "compiling the kernels failed"
    echo "$KERNEL_HASH" > "$VENV/.stamp-kernels"
    changed=1
fi

# --- 7. a real browser for the report's test (test_report_browser.py) ----------------------
# Debian's chromium + chromium-driver (browser downloads of playwright & co. cannot be reached).
if ! command -v chromium >/dev/null 2>&1 || ! command -v chromedriver >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
        say "installing chromium chromium-driver with apt-get (the HTML report's browser test)"
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium chromium-driver >/dev/null
    else
        say "warning: chromium / chromedriver missing and not root: the browser test of the report cannot run"
    fi
fi

if [ "$changed" = 1 ]; then
    "$VPY" -c 'import rclpy, std_srvs.srv, diagnostic_msgs.msg, geometry_msgs.msg, tire_enveloping_msgs.msg' \
        || die "the venv does not import rclpy and the messages"
    say "done: .venv is ready"
else
    say "up to date"
fi
