#!/usr/bin/env bash
# Installs what bvhforge needs to build and test on Debian or Ubuntu: a C++20 compiler with
# OpenMP, CMake, Ninja, libpng, zlib and GoogleTest. Does nothing when all are present.
# CUDA (nvcc) is optional: the CUDA backend is built when it is found.
set -euo pipefail

packages=(g++ cmake ninja-build pkg-config libpng-dev zlib1g-dev libgtest-dev)
missing=()
for p in "${packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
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
