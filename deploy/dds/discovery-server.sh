#!/usr/bin/env bash
# Runs the Fast DDS discovery server that deploy/dds/fastdds-discovery-client.xml
# points at. Usage: deploy/dds/discovery-server.sh [LISTEN_ADDRESS] [PORT] [SERVER_ID]
set -euo pipefail
address="${1:-127.0.0.1}"
port="${2:-11811}"
id="${3:-0}"
exec fast-discovery-server -i "$id" -l "$address" -p "$port"
