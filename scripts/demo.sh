#!/usr/bin/env bash
# The demo, run by `./frontel demo` inside a private network namespace.
#
# The simulated NBV task needs frontel-sim, -sensor, -tsdf, -map, -scorer and
# -executive (issues #4-#8). Until they exist, this runs what does: the bus
# foundation as a user would see it: a process publishing heartbeats and
# answering probes, a monitor, round trips with retry, a 3 MB chunked payload,
# and lcm-logger recording it all.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${FRONTEL_BUILD_DIR:-$ROOT/build}
BIN=$BUILD/bin
[ "${FRONTEL_ISOLATED:-}" = 1 ] || { echo "demo: run it as ./frontel demo (inside a private network namespace)" >&2; exit 1; }

missing=()
for service in frontel-sim frontel-sensor frontel-tsdf frontel-map frontel-scorer frontel-executive; do
  [ -x "$BIN/$service" ] || missing+=("$service")
done
echo "=== frontel demo"
if [ ${#missing[@]} -gt 0 ]; then
  echo "The simulated NBV task is not built yet (missing: ${missing[*]})."
  echo "Running what exists: the LCM bus foundation."
fi

url=$("$BIN/frontel-bustool" url)
out=$BUILD/demo
mkdir -p "$out"
log=$out/demo.lcmlog
pids=()
cleanup() { kill "${pids[@]}" 2>/dev/null || true; wait 2>/dev/null || true; }
trap cleanup EXIT

echo "--- bus: $url"
lcm-logger --quiet --force --lcm-url="$url" "$log" &
pids+=($!)
"$BIN/frontel-bustool" echo --for 30 2>"$out/echo.log" &
pids+=($!)
sleep 0.5
"$BIN/frontel-bustool" monitor --for 2.5 2>/dev/null &
monitor=$!
sleep 3
wait $monitor || true

echo "--- 50 round trips and one 3 MB payload in chunks"
status=0
"$BIN/frontel-bustool" ping --count 50 --size 1000 --large 3000000 2>/dev/null || status=$?
sleep 0.3
kill -INT "${pids[0]}" 2>/dev/null || true
wait "${pids[0]}" 2>/dev/null || true

echo "--- recorded $(stat -c %s "$log") bytes to $log"
echo "    replay it: ./frontel isolated lcm-logplayer --lcm-url='$url' $log"
if [ $status -eq 0 ]; then echo "=== demo done: every probe answered"; else echo "=== demo: probes were lost (status $status)"; fi
exit $status
