#!/usr/bin/env bash
# README command 1: install, build, and run the main job on its embedded default:
# a local coordinator with 2 worker processes (Fast DDS, loopback) training ADP on
# Case 1, writing the value table, the convergence curve, a summary and a plot.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh" "$root/build"
cd "$root"
out="$root/out/quickstart"
mkdir -p "$out"
"$root/build/hhadp" train --scenario scenarios/case1.toml --workers 2 --iterations "${HHADP_QUICKSTART_ITERATIONS:-3000}" \
  --out "$out"
"$root/build/hhadp" plot --kind convergence --in "$out/convergence.csv" --out "$out" || true
echo "results in $out: value_table.h5, convergence.csv, coordinator_summary.json, convergence.png"
