#!/usr/bin/env bash
# What scheduling the bridge needs on a loaded machine, measured: perception and the planner
# node stream a shipped scenario for 20 s (800 frames at 40 Hz) while stress-ng keeps every
# core busy twice over and churns memory, once per scheduling set-up, and the node's last
# health line is reduced to a table row (missed deadlines and stale frames while streaming,
# deadline slack). Run from the repository root:
#   bash shm-bridge/scheduling.sh
# Needs root (or CAP_SYS_NICE) for SCHED_FIFO; installs stress-ng when it is missing.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v stress-ng >/dev/null 2>&1; then
  as_root=()
  if [ "$(id -u)" -ne 0 ]; then as_root=(sudo); fi
  "${as_root[@]}" apt-get update && "${as_root[@]}" apt-get install -y stress-ng
fi
cargo build --release --locked -p rocmpc-shm-bridge --bins
bin=target/release
cores=$(nproc)
last=$((cores - 1))
frames=800

run() { # name, prefix for the node, prefix for perception
  local name=$1 node_wrap=$2 perc_wrap=$3 prefix="sched-$$-$RANDOM"
  # Another program's load, in a session of its own: two CPU workers per core, and one
  # worker dirtying memory per core (page faults, cache and TLB pressure).
  setsid stress-ng --cpu $((2 * cores)) --vm "$cores" --vm-bytes 256M --timeout 60s \
    >/dev/null 2>&1 &
  local hog=$!
  sleep 1
  # shellcheck disable=SC2086
  # The scenario's host is the paper's passenger car: the node's default settings.
  $node_wrap "$bin/rocmpc-planner-node" --prefix "$prefix" 2>"/tmp/$prefix-node.log" &
  local node=$!
  sleep 0.5
  # shellcheck disable=SC2086
  $perc_wrap "$bin/rocmpc-perception" --prefix "$prefix" --scenario s2-straight-van-80 \
    --frames "$frames" 2>"/tmp/$prefix-perception.log"
  # Stopped right after the last frame: the deadlines it then misses are not counted.
  kill -INT "$node"
  wait "$node" || true
  kill "$hog" 2>/dev/null || true
  pkill -f "stress-ng --cpu $((2 * cores))" 2>/dev/null || true
  wait "$hog" 2>/dev/null || true
  local line
  line=$(grep 'stopped (' "/tmp/$prefix-node.log" | tail -1)
  field() { sed -n "s/.* $1=\([^ ]*\).*/\1/p" <<<"$line"; }
  local unanswered
  unanswered=$(sed -n 's/.*frames sent with no plan for [0-9]* frames \([0-9]*\).*/\1/p' \
    "/tmp/$prefix-perception.log")
  # The node misses one deadline after the last frame before SIGINT arrives at most.
  printf '| %s | %s | %s | %s | %s | %s | %s |\n' "$name" "$(field received)" \
    "$(field deadline_missed)" "$(field stale)" "$(field slack_p01_ms)" \
    "$(field slack_min_ms)" "$unanswered"
  rm -f "/tmp/$prefix-node.log" "/tmp/$prefix-perception.log"
}

echo "| scheduling of both processes | frames | missed deadlines | stale | slack p1, ms | slack min, ms | frames perception saw unanswered |"
echo "|---|---|---|---|---|---|---|"
run "default (SCHED_OTHER)" "" ""
run "pinned to core $last (taskset)" "taskset -c $last" "taskset -c $last"
run "SCHED_FIFO 50 (chrt)" "chrt -f 50" "chrt -f 50"
run "SCHED_FIFO 50 and pinned" "chrt -f 50 taskset -c $last" "chrt -f 50 taskset -c $last"
