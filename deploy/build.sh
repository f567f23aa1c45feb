#!/usr/bin/env bash
# Configures and builds hhadp. Usage: deploy/build.sh [BUILD_DIR] [extra cmake args...]
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
shift || true
gen=()
command -v ninja >/dev/null && gen=(-G Ninja)
cmake -S "$root" -B "$build" "${gen[@]}" -DCMAKE_BUILD_TYPE="${HHADP_BUILD_TYPE:-Release}" "$@"
cmake --build "$build" --parallel "$(nproc)"
