#!/usr/bin/env bash
# Multi-host test on one machine: the coordinator and two workers each run in their
# own network namespace ("host"), joined by veth links to a Linux bridge in a hub
# namespace (a one-segment LAN). Multicast is OFF (the interfaces have no MULTICAST
# flag and both vendors' configs disable it); discovery is by unicast peers from
# deploy/dds/make-peers-profiles.sh; Fast DDS is UDP-only because /dev/shm is
# shared between namespaces, unlike between real hosts. The run trains Case 1 in
# sync mode and must export a CSV table byte-identical to a single-host run
# (deploy/launch-local.sh: coordinator + 2 workers on loopback, default namespace)
# with the same seed, iterations and round size.
#
#   netns_training.sh --hhadp BIN --source DIR [--coordinator-dds V] [--worker-dds V]
#                     [--worker-peers all|coordinator] [--iterations N] [--round-paths R]
#
# --worker-peers coordinator: workers list only the coordinator, by the host name
# "hhadp-coordinator" (as with the Kubernetes Service name in deploy/k8s/hhadp.yaml;
# resolved through /etc/netns/<ns>/hosts, which `ip netns exec` mounts over
# /etc/hosts); all: every host lists every host's address (as deploy/slurm does).
# Exit: 0 pass, 1 fail, 77 skip (no permission to create network namespaces).
# Addresses 10.231.0.0/24 exist only inside the namespaces this script creates and
# deletes (trap, also on failure or signal); nothing outside them is touched.
set -euo pipefail

hhadp=""
src=""
coord_dds=fastdds
worker_dds=fastdds
worker_peers=all
iterations=64
round_paths=8
seed=20240611
while [ $# -gt 0 ]; do
  case "$1" in
    --hhadp) hhadp="$2"; shift 2 ;;
    --source) src="$2"; shift 2 ;;
    --coordinator-dds) coord_dds="$2"; shift 2 ;;
    --worker-dds) worker_dds="$2"; shift 2 ;;
    --worker-peers) worker_peers="$2"; shift 2 ;;
    --iterations) iterations="$2"; shift 2 ;;
    --round-paths) round_paths="$2"; shift 2 ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
if [ ! -x "$hhadp" ] || [ ! -d "$src" ]; then
  echo "usage: $0 --hhadp BIN --source DIR ..." >&2
  exit 2
fi
hhadp="$(realpath "$hhadp")"
src="$(realpath "$src")"

t_start=$(date +%s.%N)
since() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
log() { echo "[multihost $(since "$t_start")s] $*"; }

# Unique per invocation, so parallel ctest runs never share a namespace, a run id
# or (for the loopback reference run, which is in the default namespace) a domain.
tag="hhmh$$"
domain_local=$((20 + $$ % 180))
domain_netns=$((domain_local + 1))
subnet=10.231.0
declare -A addr=([c]="$subnet.1" [w1]="$subnet.2" [w2]="$subnet.3")
work="$(mktemp -d "${TMPDIR:-/tmp}/hhadp-multihost.XXXXXX")"
created_ns=()
pids=()

# shellcheck disable=SC2317  # invoked by the EXIT trap
cleanup() {
  local rc=$?
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  # Deleting a namespace destroys the veth ends and the bridge inside it.
  for ns in "${created_ns[@]}"; do
    ip netns del "$ns" 2>/dev/null || true
    rm -rf "/etc/netns/$ns"
  done
  rmdir /etc/netns 2>/dev/null || true  # only if empty, i.e. nobody else uses it
  if { [ "$rc" -eq 0 ] || [ "$rc" -eq 77 ]; } && [ -z "${HHADP_KEEP_MULTIHOST:-}" ]; then
    rm -rf "$work"
  else
    echo "[multihost] logs and outputs kept in $work"
  fi
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 1' INT TERM HUP

# Runs a command in the background and waits for it: bash runs a signal trap only
# between commands, and `wait` returns at once on a signal, a foreground child not.
run_waited() {
  "$@" &
  local p=$!
  pids+=("$p")
  wait "$p"
}

# Time limits: reference 60 s + netns run 70 s + set-up < CTest's 180 s, so CTest's
# timeout (SIGKILL, no trap) is never what ends this script. Namespaces left by a
# run that was SIGKILLed anyway are named hhmh<pid>-*: remove those whose pid is gone.
for ns in $(ip netns list 2>/dev/null | awk '{print $1}' | grep -E '^hhmh[0-9]+-(hub|c|w1|w2)$' || true); do
  owner="${ns#hhmh}"
  owner="${owner%%-*}"
  if ! kill -0 "$owner" 2>/dev/null; then
    ip netns del "$ns" 2>/dev/null || true
    rm -rf "/etc/netns/$ns"
  fi
done

# ---- preflight: skip only if namespaces cannot be created ------------------------
if ! command -v ip >/dev/null; then
  echo "SKIP: no 'ip' command (iproute2), cannot create network namespaces"
  exit 77
fi
if ! err="$(ip netns add "$tag-hub" 2>&1)"; then
  echo "SKIP: 'ip netns add' is not permitted here ($err); needs root or CAP_SYS_ADMIN+CAP_NET_ADMIN"
  exit 77
fi
created_ns+=("$tag-hub")

# ---- topology: hub netns with bridge br0; c, w1, w2 each with eth0 on the bridge --
ip -n "$tag-hub" link add br0 type bridge
ip -n "$tag-hub" link set br0 up
ip -n "$tag-hub" link set lo up
for n in c w1 w2; do
  ns="$tag-$n"
  ip netns add "$ns"
  created_ns+=("$ns")
  # Created directly inside the namespaces: no interface ever appears in the
  # default namespace, so names cannot clash with the host or a parallel run.
  ip link add eth0 netns "$ns" type veth peer name "p-$n" netns "$tag-hub"
  ip -n "$tag-hub" link set "p-$n" master br0 up
  ip -n "$ns" link set lo up
  # No MULTICAST flag: proves the run needs no multicast at all.
  ip -n "$ns" link set eth0 multicast off
  ip -n "$ns" addr add "${addr[$n]}/24" dev eth0
  ip -n "$ns" link set eth0 up
done
log "namespaces ${created_ns[*]}: c=${addr[c]} w1=${addr[w1]} w2=${addr[w2]} (bridge in $tag-hub, multicast off)"

# ---- UDP buffers: both vendors' configs ask for 4 MB ------------------------------
for n in c w1 w2; do
  for key in net.core.rmem_max net.core.wmem_max; do
    v="$(ip netns exec "$tag-$n" sysctl -n "$key")"
    if [ "$v" -lt 4194304 ]; then
      # Per-namespace on newer kernels; otherwise it is the host's setting.
      ip netns exec "$tag-$n" sysctl -q -w "$key=4194304" 2>/dev/null || {
        echo "FAIL: $key=$v in $tag-$n < 4194304 and not settable there;" \
          "set it on the host: sysctl -w $key=4194304 (docs/DEPLOY.md)"
        exit 1
      }
    fi
  done
done
log "net.core.rmem_max/wmem_max >= 4194304 in every namespace"

coord_args=(--scenario "$src/scenarios/case1.toml" --mode sync --iterations "$iterations"
            --round-paths "$round_paths" --seed "$seed")

# ---- reference: one host, loopback, default namespace -----------------------------
t0=$(date +%s.%N)
run_waited timeout 60 "$src/deploy/launch-local.sh" --hhadp "$hhadp" --workers 2 --dds fastdds \
  --domain "$domain_local" --run-id "$tag-local" --log-dir "$work/local" -- \
  "${coord_args[@]}" --out "$work/local/out" >"$work/local-coordinator.log" 2>&1 || {
  echo "FAIL: local reference run failed:"; tail -20 "$work/local-coordinator.log"; exit 1; }
local_s="$(since "$t0")"
"$hhadp" export --table "$work/local/out/value_table.h5" --out "$work/local.csv" >/dev/null
log "local reference (fastdds loopback, 2 workers): ${local_s}s"

# ---- profiles per host -------------------------------------------------------------
for n in c w1 w2; do
  if [ "$n" = c ] || [ "$worker_peers" = all ]; then
    peers="${addr[c]},${addr[w1]},${addr[w2]}"
  else
    peers="hhadp-coordinator"
    mkdir -p "/etc/netns/$tag-$n"
    printf '127.0.0.1 localhost\n%s hhadp-coordinator\n' "${addr[c]}" >"/etc/netns/$tag-$n/hosts"
  fi
  "$src/deploy/dds/make-peers-profiles.sh" "$work/profiles-$n" "$peers" "${addr[$n]}" >/dev/null
done
participant_args() {  # $1 = vendor, $2 = host; prints one flag per line
  if [ "$1" = fastdds ]; then
    printf '%s\n' --participant-profiles "$work/profiles-$2/fastdds-peers.xml" --participant-profile hhadp_peers
  else
    printf '%s\n' --cyclone-config "file://$work/profiles-$2/cyclone-peers.xml"
  fi
}

# ---- the multi-host run ------------------------------------------------------------
t0=$(date +%s.%N)
for n in w1 w2; do
  mapfile -t pargs < <(participant_args "$worker_dds" "$n")
  timeout 90 ip netns exec "$tag-$n" "$hhadp" worker --dds "$worker_dds" \
    --domain "$domain_netns" --run-id "$tag-netns" --worker-id "$n" \
    --coordinator-timeout-s 60 "${pargs[@]}" >"$work/worker-$n.log" 2>&1 &
  pids+=("$!")
done
mapfile -t pargs < <(participant_args "$coord_dds" c)
# --min-workers 2: the first lease waits for both remote workers, so a slow discovery
# in one namespace cannot leave it without work in a run this short.
if ! run_waited timeout 70 ip netns exec "$tag-c" "$hhadp" coordinator --dds "$coord_dds" \
  --domain "$domain_netns" --run-id "$tag-netns" --min-workers 2 "${pargs[@]}" "${coord_args[@]}" \
  --out "$work/netns/out" >"$work/netns-coordinator.log" 2>&1; then
  echo "FAIL: coordinator in $tag-c failed:"; tail -20 "$work/netns-coordinator.log"
  for n in w1 w2; do echo "--- worker $n:"; tail -5 "$work/worker-$n.log"; done
  exit 1
fi
netns_s="$(since "$t0")"
for p in "${pids[@]}"; do wait "$p" || true; done  # they stop on the coordinator's stop
pids=()
"$hhadp" export --table "$work/netns/out/value_table.h5" --out "$work/netns.csv" >/dev/null
log "netns run (coordinator $coord_dds, workers $worker_dds, peers $worker_peers): ${netns_s}s"

# ---- checks --------------------------------------------------------------------------
status=0
total=0
for n in w1 w2; do
  # Both remote workers must have joined (run announcement and table snapshot came
  # across the namespaces). How the 64 paths split between them is scheduling: on
  # a loaded machine a worker that starts late can find the run already done.
  if ! grep -q "^\[worker $n\] joined run $tag-netns" "$work/worker-$n.log"; then
    echo "FAIL: worker $n in $tag-$n never joined the run:"; cat "$work/worker-$n.log"; status=1
  fi
  # "[worker w1] 32 paths, ..."
  paths="$(sed -n "s/^\[worker $n\] \([0-9]*\) paths.*/\1/p" "$work/worker-$n.log")"
  log "worker $n: ${paths:-?} paths"
  total=$((total + ${paths:-0}))
done
# All the work was done across the namespaces (no other worker is in that network).
if [ "$total" -lt "$iterations" ]; then
  echo "FAIL: the remote workers report $total paths, fewer than $iterations"; status=1
fi
applied="$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["paths_applied"])' \
  "$work/netns/out/coordinator_summary.json" 2>/dev/null || grep -o '"paths_applied": [0-9]*' \
  "$work/netns/out/coordinator_summary.json" | grep -o '[0-9]*$')"
if [ "$applied" != "$iterations" ]; then
  echo "FAIL: coordinator applied $applied paths, expected $iterations"; status=1
fi
if cmp -s "$work/local.csv" "$work/netns.csv"; then
  log "PASS: tables bit-identical ($(wc -l <"$work/netns.csv") CSV lines," \
    "sha256 $(sha256sum "$work/netns.csv" | cut -c1-16)); local ${local_s}s, netns ${netns_s}s"
else
  echo "FAIL: the netns table differs from the local one:"
  diff "$work/local.csv" "$work/netns.csv" | head -10 || true
  status=1
fi
exit "$status"
