#!/usr/bin/env bash
# Starts one hhadp coordinator and N worker processes on this host, over DDS on the
# loopback interface (deploy/dds/*-loopback.xml: UDP on 127.0.0.1, no multicast,
# no shared memory, so nothing is left in /dev/shm), and waits for the run to end.
#
#   deploy/launch-local.sh [options] -- COORDINATOR-ARGS...
#
#   --hhadp BIN        hhadp binary (default: $HHADP_BIN, else build/hhadp)
#   --workers N        worker processes (default 2)
#   --dds V            vendor of the coordinator: fastdds|cyclone (default fastdds)
#   --worker-dds V     vendor of the workers (default: same as --dds; mixed works)
#   --domain D         DDS domain id 0..232 (default 0)
#   --run-id R         run id = DDS partition (default local-<pid>)
#   --log-dir DIR      worker logs DIR/worker-<i>.log (default: current directory)
#   COORDINATOR-ARGS   passed to `hhadp coordinator` (--scenario, --mode, --out, ...)
#
# Example: deploy/launch-local.sh --workers 2 -- --scenario scenarios/case1.toml \
#            --mode sync --iterations 64 --round-paths 8 --out runs/r1
# Exit status: the coordinator's. Used by tests/multihost/netns_training.sh as the
# single-host reference run. `hhadp train --workers N` does the same in one
# command but always uses the vendor's default participant set-up (SHM+multicast
# for Fast DDS); this script pins the loopback profiles and lets you mix vendors.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
hhadp="${HHADP_BIN:-$root/build/hhadp}"
workers=2
dds=fastdds
worker_dds=""
domain=0
run_id="local-$$"
log_dir="."
while [ $# -gt 0 ]; do
  case "$1" in
    --hhadp) hhadp="$2"; shift 2 ;;
    --workers) workers="$2"; shift 2 ;;
    --dds) dds="$2"; shift 2 ;;
    --worker-dds) worker_dds="$2"; shift 2 ;;
    --domain) domain="$2"; shift 2 ;;
    --run-id) run_id="$2"; shift 2 ;;
    --log-dir) log_dir="$2"; shift 2 ;;
    --) shift; break ;;
    *) echo "$0: unknown option $1 (coordinator arguments go after --)" >&2; exit 2 ;;
  esac
done
worker_dds="${worker_dds:-$dds}"
[ -x "$hhadp" ] || { echo "$0: no hhadp binary at $hhadp (--hhadp or HHADP_BIN)" >&2; exit 2; }
[[ "$workers" =~ ^[0-9]+$ ]] || { echo "$0: --workers must be a number" >&2; exit 2; }

# The participant set-up flags of each vendor (loopback profiles from this tree).
fastdds_pargs=(--participant-profiles "$root/deploy/dds/fastdds-loopback.xml"
               --participant-profile hhadp_loopback)
cyclone_pargs=(--cyclone-config "file://$root/deploy/dds/cyclone-loopback.xml")
for v in "$dds" "$worker_dds"; do
  case "$v" in fastdds|cyclone) ;; *) echo "$0: unknown vendor $v" >&2; exit 2 ;; esac
done
if [ "$dds" = fastdds ]; then coord_pargs=("${fastdds_pargs[@]}"); else coord_pargs=("${cyclone_pargs[@]}"); fi
if [ "$worker_dds" = fastdds ]; then worker_pargs=("${fastdds_pargs[@]}"); else worker_pargs=("${cyclone_pargs[@]}"); fi

mkdir -p "$log_dir"
pids=()
# shellcheck disable=SC2317  # invoked by the EXIT trap
cleanup() {
  # Only our own children, by pid: SIGTERM lets them leave the DDS domain cleanly.
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
}
trap cleanup EXIT
trap 'exit 130' INT TERM

for i in $(seq 1 "$workers"); do
  # A worker exits by itself on the coordinator's stop message; the timeout only
  # matters if the coordinator dies without sending it.
  "$hhadp" worker --dds "$worker_dds" --domain "$domain" --run-id "$run_id" \
    --worker-id "$(hostname -s)-$$-w$i" --coordinator-timeout-s 60 "${worker_pargs[@]}" \
    >"$log_dir/worker-$i.log" 2>&1 &
  pids+=("$!")
done

# In the background + wait, so that a SIGINT/SIGTERM to this script runs the trap
# (and reaches the coordinator) at once instead of after the coordinator ends.
"$hhadp" coordinator --dds "$dds" --domain "$domain" --run-id "$run_id" "${coord_pargs[@]}" "$@" &
coordinator=$!
pids+=("$coordinator")
rc=0
wait "$coordinator" || rc=$?

# Give the workers time to see the stop message and print their summaries.
for _ in $(seq 1 100); do
  alive=0
  for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
  [ "$alive" -eq 0 ] && break
  sleep 0.1
done
exit "$rc"
