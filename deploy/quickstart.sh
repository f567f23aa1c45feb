#!/usr/bin/env bash
# README command 1: install, build, and run the main job on its embedded default:
# a local coordinator with 2 worker processes (Cyclone DDS, loopback; Fast DDS works
# too but its lease round trips are slower here, see docs/PERFORMANCE.md) training ADP
# (Algorithm 1, 2e5 sample paths) on Case 1, writing the value and greedy policy tables,
# the convergence curve, a summary and plots.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh" "$root/build"
cd "$root"
out="$root/out/quickstart"
mkdir -p "$out"
"$root/build/hhadp" train --scenario scenarios/case1.toml --workers 2 --dds cyclone \
  --iterations "${HHADP_QUICKSTART_ITERATIONS:-200000}" --out "$out"
echo "results in $out: value_table.h5, policy.csv, convergence.csv, summary.json, *.png"
