#!/usr/bin/env bash
# README command 1: install, build, and run the main job on its embedded default.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/deploy/install-deps.sh"
"$root/deploy/build.sh" "$root/build"
cd "$root"
out="$root/out/quickstart"
mkdir -p "$out"
"$root/build/hhadp" simulate --scenario scenarios/case1.toml --schedule scenarios/case1_schedule.csv \
  --out "$out/trajectory.csv"
echo "trajectory written to $out/trajectory.csv"
