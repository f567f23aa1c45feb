#!/usr/bin/env bash
# README command 2: install, build with warnings as errors, and run the whole test suite.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh" "$root/build" -DHHADP_WERROR=ON
cd "$root/build"
ctest --output-on-failure --timeout 900 -j "$(nproc)"
