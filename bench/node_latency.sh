#!/usr/bin/env bash
# Node latency benchmark: `lunar-dust node` with an atlas, driven by a Cyclone DDS peer
# (bench/node_latency.py) at a steady input rate, both inside a fresh loopback-only network
# namespace (root and util-linux's unshare needed; Cyclone DDS's Python binding from PyPI).
#
#   bench/node_latency.sh NODE_CONFIG [SECONDS] [RATE_HZ] [PEER_ARGS...]
#
# PEER_ARGS go to the peer: `--thrust-n 2000` also drives and times the plume path (a
# configuration with plume_config, e.g. bench/node_latency_plume.yaml).
# Prints the peer's JSON line (latency percentiles in ms). LUNAR_DUST names the binary
# (default target/release/lunar-dust).
set -euo pipefail
if [[ -z "${LUNAR_DUST_IN_NETNS:-}" ]]; then
    exec unshare -n env LUNAR_DUST_IN_NETNS=1 bash "$0" "$@"
fi
cd "$(dirname "$0")/.."
config=${1:?usage: bench/node_latency.sh NODE_CONFIG [SECONDS] [RATE_HZ]}
seconds=${2:-60}
rate=${3:-100}
bin=${LUNAR_DUST:-target/release/lunar-dust}
python3 -c 'import cyclonedds' 2>/dev/null || python3 -m pip install --quiet cyclonedds==11.0.1
ip link set lo up
domain=42
"$bin" node --config "$config" --domain-id "$domain" 2>"${TMPDIR:-/tmp}/node_latency.log" &
node=$!
trap 'kill -INT "$node" 2>/dev/null || true' EXIT
python3 bench/node_latency.py --domain "$domain" --seconds "$seconds" --rate-hz "$rate" "${@:4}"
kill -INT "$node"
wait "$node" || true
trap - EXIT
