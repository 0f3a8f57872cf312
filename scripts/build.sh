#!/usr/bin/env bash
# Installs the dependencies (scripts/install-deps.sh), configures and builds bvhforge and its
# tests in ./build (or $BVHF_BUILD_DIR). Extra arguments go to CMake's configure step.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BVHF_BUILD_DIR:-$root/build}"
if [ "${BVHF_SKIP_DEPS:-0}" != "1" ]; then
  "$root/scripts/install-deps.sh"
fi
generator=()
if command -v ninja >/dev/null 2>&1 && [ ! -f "$build/Makefile" ]; then generator=(-G Ninja); fi
cmake -S "$root" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE="${BVHF_BUILD_TYPE:-Release}" "$@" >/dev/null
cmake --build "$build" -j"$(nproc)"
