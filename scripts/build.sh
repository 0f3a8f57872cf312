#!/usr/bin/env bash
# Installs the dependencies (scripts/install-deps.sh), configures and builds bvhforge, its Python
# module and its tests in ./build (or $BVHF_BUILD_DIR). Extra arguments go to CMake's configure
# step. The Python module is built against .venv/bin/python (or $BVHF_VENV), where install-deps.sh
# put nanobind and pytest.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BVHF_BUILD_DIR:-$root/build}"
venv="${BVHF_VENV:-$root/.venv}"
if [ "${BVHF_SKIP_DEPS:-0}" != "1" ]; then
  "$root/scripts/install-deps.sh"
fi
generator=()
if command -v ninja >/dev/null 2>&1 && [ ! -f "$build/Makefile" ]; then generator=(-G Ninja); fi
python=()
if [ -x "$venv/bin/python" ]; then python=(-DPython_EXECUTABLE="$venv/bin/python"); fi
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE="${BVHF_BUILD_TYPE:-Release}" "${python[@]}" "$@" >/dev/null
cmake --build "$build" -j"$(nproc)"
