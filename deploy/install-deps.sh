#!/usr/bin/env bash
# Installs every Debian package hhadp needs to build, test, plot and report.
# Used by both README commands and by .ci/run. Safe to run again.
set -euo pipefail
PACKAGES=(
  build-essential cmake ninja-build pkg-config git clang-format
  libeigen3-dev libsuitesparse-dev libboost-dev libtomlplusplus-dev libcli11-dev libspdlog-dev libfmt-dev
  libhdf5-dev nlohmann-json3-dev libgtest-dev libgmock-dev libbenchmark-dev
  libfastrtps-dev fastddsgen fastdds-tools cyclonedds-dev cyclonedds-tools openssl
  gnuplot-nox python3 python3-h5py python3-numpy chromium iproute2 procps faketime
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -ne 0 ] && SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
