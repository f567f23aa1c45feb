#!/bin/sh
# Distributed-power figures of docs/RESULTS.md "Distributed power": the rules' tuning,
# every method on both models with and without the disturbance, and the correlated
# disturbance, the calm trip. Usage:
#   bench/dp_study.sh BUILD_DIR OUT_DIR [ADP_CASE1_DIR ADP_CASE2_DIR [ADP_CALM_DIR]]
# (the ADP tables from `hhadp train --scenario scenarios/S.toml --config
# scenarios/train/S.train.toml --out DIR`, S = case1_dp, case2_dp, case2_dp_calm).
# Serial, about 10 minutes.
set -eu
hhadp="$1/hhadp"
out="$2"
adp1="${3:-}"
adp2="${4:-}"
adpc="${5:-}"
mkdir -p "$out"
rules="lcs,lcs_sync_db,lcs_fence,lcs_const_db,lcs_fence_damped"
for case in case1_dp case2_dp; do
  for rule in lcs_fence lcs_const_db lcs_sync_db lcs_fence_damped; do
    "$hhadp" --quiet tune --scenario "scenarios/$case.toml" --rule "$rule" --model full \
      --runs 20 > "$out/tune_${case}_${rule}.md"
  done
done
policies1="$rules${adp1:+,adp:$adp1}"
policies2="$rules${adp2:+,adp:$adp2}"
policiesc="$rules${adpc:+,adp:$adpc}"
for rule in lcs_fence lcs_const_db lcs_sync_db lcs_fence_damped; do
  "$hhadp" --quiet tune --scenario scenarios/case2_dp_calm.toml --rule "$rule" --model full \
    --runs 1 > "$out/tune_case2_dp_calm_${rule}.md"
done
for model in group full; do
  "$hhadp" --quiet evaluate --scenario scenarios/case1_dp.toml --policies "$policies1" \
    --runs 1 --model "$model" --no-plots --out "$out/case1_dp_$model"
  "$hhadp" --quiet evaluate --scenario scenarios/case2_dp.toml --policies "$policies2" \
    --runs 100 --model "$model" --no-plots --out "$out/case2_dp_$model"
  "$hhadp" --quiet evaluate --scenario scenarios/case2_dp.toml --policies "$policies2" \
    --runs 1 --model "$model" --no-disturbance --no-plots --out "$out/case2_dp_${model}_w0"
  "$hhadp" --quiet evaluate --scenario scenarios/case2_dp_correlated.toml --policies "$rules" \
    --runs 100 --model "$model" --no-plots --out "$out/case2_dp_correlated_$model"
  "$hhadp" --quiet evaluate --scenario scenarios/case2_dp_calm.toml --policies "$policiesc" \
    --runs 1 --model "$model" --no-plots --out "$out/case2_dp_calm_$model"
done
echo "wrote $out"
