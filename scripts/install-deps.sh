#!/usr/bin/env bash
# Installs what bvhforge needs to build and test on Debian or Ubuntu: a C++20 compiler with
# OpenMP, CMake, Ninja, libpng, zlib, libdeflate, GoogleTest, Google Highway (SIMD), and for glTF tinygltf,
# nlohmann-json and meshoptimizer (Debian packages), and for the Python package
# and its tests a virtual environment .venv/ with nanobind, NumPy, pytest and scikit-build-core
# (PyPI). Does nothing that is already done. CUDA (nvcc) is optional: the CUDA backend is built
# when it is found.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

packages=(g++ cmake ninja-build pkg-config libpng-dev zlib1g-dev libdeflate-dev libgtest-dev libhwy-dev
          libtinygltf-dev nlohmann-json3-dev libmeshoptimizer-dev)
# Python with its headers and venv: Debian's, unless a python3 with both is already on the PATH.
if ! python3 -c 'import sysconfig, venv, os; assert os.path.exists(sysconfig.get_paths()["include"] + "/Python.h")' 2>/dev/null; then
  packages+=(python3 python3-dev python3-venv)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "install-deps: missing ${missing[*]} and no apt-get here; install them by hand" >&2
    exit 1
  fi
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    if command -v sudo >/dev/null 2>&1; then sudo="sudo"; else
      echo "install-deps: need root (or sudo) to install ${missing[*]}" >&2; exit 1
    fi
  fi
  echo "install-deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The Python side, in a virtual environment of the checkout's own (BVHF_VENV to put it elsewhere).
venv="${BVHF_VENV:-$root/.venv}"
python_packages=(nanobind numpy pytest scikit-build-core)
if [ ! -x "$venv/bin/python" ]; then
  echo "install-deps: creating the Python environment $venv"
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c 'import nanobind, numpy, pytest, scikit_build_core' 2>/dev/null; then
  echo "install-deps: installing ${python_packages[*]} into $venv"
  "$venv/bin/python" -m pip install -q --upgrade pip
  "$venv/bin/python" -m pip install -q "${python_packages[@]}"
fi
