#!/usr/bin/env bash
# Installs the Debian packages dfm needs to build, test and benchmark.
# Idempotent: does nothing (and prints nothing) when everything is already installed.
set -euo pipefail
PKGS=(
  build-essential cmake pkg-config
  libopenblas-openmp-dev liblapacke-dev
  libsuitesparse-dev libarpack2-dev
  libcyaml-dev libyaml-dev libpng-dev libcmocka-dev
  libopenmpi-dev openmpi-bin
  clang libclang-rt-14-dev
  python3-numpy python3-scipy python3-torch
  python3-pytest python3-venv python3-pip python3-setuptools python3-wheel
)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "install-deps: installing ${missing[*]}"
SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
