#!/usr/bin/env bash
# Slurm batch TEMPLATE for one hhadp training run (no Slurm on the machine this was
# written on: shellcheck-clean, the profile generation is the one
# tests/multihost/netns_training.sh runs, but the job itself was not run).
#
#   sbatch --nodes=4 --ntasks-per-node=2 deploy/slurm/hhadp.sbatch RUN_ID [COORDINATOR-ARGS...]
#   e.g. sbatch -N 4 --ntasks-per-node=2 deploy/slurm/hhadp.sbatch case1-r1 --mode async --iterations 20000
#
# Coordinator on the first node of the allocation, one worker per task on every
# node (so the first node runs the coordinator and its workers side by side). Runs
# in the submit directory, which must be on a file system all nodes share (the
# generated DDS profiles are read from it). Outputs: runs/RUN_ID/ (table, summary,
# checkpoint), logs: runs/RUN_ID/logs/.
# Discovery: unicast peers = every node of the allocation, multicast off (HPC
# fabrics rarely route multicast). Environment: HHADP_ROOT (tree, default the submit
# dir), HHADP_BIN, HHADP_DDS (fastdds|cyclone), HHADP_DOMAIN, HHADP_SCENARIO.
#SBATCH --job-name=hhadp
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=2
#SBATCH --time=01:00:00
#SBATCH --output=hhadp-%j.out
set -euo pipefail

if [ $# -lt 1 ]; then
  echo "usage: sbatch [slurm options] $0 RUN_ID [COORDINATOR-ARGS...]" >&2
  exit 2
fi
run_id="$1"
shift
# Slurm copies the batch script to a spool directory, so locate the tree from the
# submit directory (or HHADP_ROOT) rather than from $0.
root="${HHADP_ROOT:-$SLURM_SUBMIT_DIR}"
hhadp="${HHADP_BIN:-$root/build/hhadp}"
dds="${HHADP_DDS:-fastdds}"
domain="${HHADP_DOMAIN:-0}"
scenario="${HHADP_SCENARIO:-$root/scenarios/case1.toml}"
out="$SLURM_SUBMIT_DIR/runs/$run_id"
mkdir -p "$out/logs" "$out/dds"

mapfile -t nodes < <(scontrol show hostnames "$SLURM_JOB_NODELIST")
head_node="${nodes[0]}"
# Node names, not addresses: both vendors resolve host names in their peer lists
# (checked for Fast DDS 2.9 and Cyclone 0.10); every node must resolve every other.
peers="$(IFS=,; echo "${nodes[*]}")"
"$root/deploy/dds/make-peers-profiles.sh" "$out/dds" "$peers"
if [ "$dds" = fastdds ]; then
  dds_args=(--participant-profiles "$out/dds/fastdds-peers.xml" --participant-profile hhadp_peers)
else
  dds_args=(--cyclone-config "file://$out/dds/cyclone-peers.xml")
fi
echo "hhadp run $run_id: coordinator on $head_node, ${SLURM_NTASKS} workers on ${nodes[*]}, $dds domain $domain"

# Workers first (they wait for the coordinator); one per task. The worker id must be
# unique in the run: node name + Slurm task rank. --overlap: the coordinator step
# below shares the first node's CPUs with these workers.
# shellcheck disable=SC2016  # expanded by each task's shell, not here
srun --overlap --kill-on-bad-exit=0 --output="$out/logs/worker-%t.log" \
  bash -c 'exec "$0" worker --run-id "$1" --dds "$2" --domain "$3" \
             --worker-id "${SLURMD_NODENAME}-${SLURM_PROCID}" --coordinator-timeout-s 120 "${@:4}"' \
  "$hhadp" "$run_id" "$dds" "$domain" "${dds_args[@]}" &
workers_step=$!

rc=0
srun --overlap --nodes=1 --ntasks=1 --nodelist="$head_node" --output="$out/logs/coordinator.log" \
  "$hhadp" coordinator --scenario "$scenario" --run-id "$run_id" --dds "$dds" --domain "$domain" \
  "${dds_args[@]}" --out "$out" "$@" || rc=$?

# Workers leave on the coordinator's stop message; after 30 s, stop the step.
for _ in $(seq 1 30); do
  kill -0 "$workers_step" 2>/dev/null || break
  sleep 1
done
kill -TERM "$workers_step" 2>/dev/null || true
wait "$workers_step" || true
echo "coordinator exit status $rc; outputs in $out"
exit "$rc"
