#!/usr/bin/env bash
# Opens a finished run's markers in RViz: scripts/view-in-rviz.sh RUN_DIR [BAG]
# Starts a roscore on a free port, plays RUN_DIR/markers.bag (written by viewer.rviz; or BAG)
# with --keep-alive so the latched map and hive transform stay, and opens RViz with
# config/combmap.rviz. Closing RViz stops everything this script started.
set -euo pipefail

usage() { echo "usage: $0 RUN_DIR [BAG]   (BAG defaults to RUN_DIR/markers.bag)" >&2; exit 2; }
[ $# -ge 1 ] && [ $# -le 2 ] || usage
run_dir=$1
bag=${2:-$run_dir/markers.bag}
[ -f "$bag" ] || { echo "error: no marker bag at '$bag' (does the pipeline have a viewer.rviz node?)" >&2; exit 2; }
config="$(cd "$(dirname "$0")/.." && pwd)/config/combmap.rviz"
for tool in roscore rviz /usr/lib/rosbag/play; do
  command -v "$tool" >/dev/null || { echo "error: $tool is not installed (run scripts/install-deps.sh)" >&2; exit 2; }
done

port=$(/usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$port"
export ROS_IP=127.0.0.1
export ROS_HOME="${ROS_HOME:-$(mktemp -d)}"
pids=()
cleanup() {
  # Stop by PID with SIGTERM (rosmaster ignores SIGINT in a background job).
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill -TERM "${pids[i]}" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT

roscore -p "$port" >"$ROS_HOME/roscore.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do
  /usr/bin/python3 -c "import xmlrpc.client, sys; xmlrpc.client.ServerProxy('$ROS_MASTER_URI').getPid('/probe')" 2>/dev/null && break
  sleep 0.1
done
/usr/lib/rosbag/play --keep-alive "$bag" >"$ROS_HOME/play.log" 2>&1 &
pids+=($!)
echo "RViz: $bag through the master at $ROS_MASTER_URI (logs in $ROS_HOME); close RViz to stop"
rviz -d "$config"
