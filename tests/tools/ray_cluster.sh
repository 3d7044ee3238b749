#!/usr/bin/env bash
# A two-node Ray cluster on loopback, the Ray driver on it, and one Ray worker killed under a
# running task; tests/distributed.rs runs it as
#   unshare -n -p -f --mount-proc tests/tools/ray_cluster.sh PORT TMP AIGD WORK DATASET SESSION...
# Its own network namespace holds only loopback (Ray listens on every interface and looks up
# the machine's address even when told 127.0.0.1; here nothing can leave), and its own PID
# namespace holds only this cluster: `ray stop` sees no other Ray, and when this script ends
# the kernel ends whatever is left in the namespace.
# Prints on stdout, one a line: `killed WORKER_PID AIGD_PID SESSION_DIR` for the kill, then the
# driver's exit status as `driver N`. Logs go to TMP/*.log.
set -euo pipefail
port=$1 tmp=$2 aigd=$3 work=$4 out=$5
shift 5
here=$(cd "$(dirname "$0")/../.." && pwd)
ip link set lo up
export RAY_USAGE_STATS_ENABLED=0
# The ray CLI of the python3 that runs the driver, wherever pip put its script.
ray() { python3 -m ray.scripts.scripts "$@"; }
trap 'ray stop --force > "$tmp/stop.log" 2>&1 || true' EXIT
node=(--node-ip-address 127.0.0.1 --num-cpus 1 --object-store-memory 80000000 --disable-usage-stats)
ray start --head --port "$port" --include-dashboard=false --temp-dir "$tmp/ray" "${node[@]}" > "$tmp/head.log" 2>&1
ray start --address "127.0.0.1:$port" "${node[@]}" > "$tmp/worker.log" 2>&1
python3 "$here/python/aigd_ray.py" --address "127.0.0.1:$port" --work "$work" -o "$out" \
  --aigd "$aigd" --num-cpus 1 --retries 3 "$@" > "$tmp/driver.out" 2> "$tmp/driver.log" &
driver=$!

# The first aigd ingest into WORK: its parent is the Ray worker running the task. Kill that
# worker and the aigd's process group (the driver starts aigd in a group of its own).
killed=
while [ -z "$killed" ] && kill -0 "$driver" 2>/dev/null; do
  for f in /proc/[0-9]*/cmdline; do
    pid=${f#/proc/}; pid=${pid%/cmdline}
    args=$( { tr "\0" " " < "$f"; } 2>/dev/null) || continue
    case "$args" in "$aigd ingest "*" -o $work "*) ;; *) continue ;; esac
    ppid=$(awk '{print $4}' "/proc/$pid/stat" 2>/dev/null) || continue
    parent=$( { tr "\0" " " < "/proc/$ppid/cmdline"; } 2>/dev/null) || continue
    case "$parent" in *ray::*|*default_worker.py*) ;; *) continue ;; esac
    kill -KILL "$ppid" 2>/dev/null || true
    kill -KILL -- "-$pid" 2>/dev/null || true
    session=${args#"$aigd ingest "}; session=${session%% -o *}
    echo "killed $ppid $pid $session"
    killed=1
    break
  done
  sleep 0.02
done
status=0
wait "$driver" || status=$?
echo "driver $status"
