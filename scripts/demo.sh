#!/usr/bin/env bash
# The demo, run by `./frontel demo` inside a private network namespace.
#
# The simulated NBV task needs frontel-executive's task loop (issue #8).
# Until it exists, this runs what does, launched and supervised through
# frontel-sheriff (with an embedded deputy) from config/procman/demo.cfg: the
# simulated arm and camera, sensor ingestion, TSDF fusion, the map server,
# the view scorer, a heartbeat monitor and lcm-logger.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${FRONTEL_BUILD_DIR:-$ROOT/build}
BIN=$BUILD/bin
[ "${FRONTEL_ISOLATED:-}" = 1 ] || { echo "demo: run it as ./frontel demo (inside a private network namespace)" >&2; exit 1; }

missing=()
for service in frontel-tsdf frontel-scorer frontel-executive; do
  [ -x "$BIN/$service" ] || missing+=("$service")
done
echo "=== frontel demo"
if [ ${#missing[@]} -gt 0 ]; then
  echo "The simulated NBV task is not built yet (missing: ${missing[*]})."
  echo "Running what exists through the sheriff: frontel-sim, frontel-sensor, frontel-tsdf,"
  echo "frontel-map, frontel-scorer, a heartbeat monitor and lcm-logger (config/procman/demo.cfg)."
fi

export FRONTEL_LCM_URL
FRONTEL_LCM_URL=$("$BIN/frontel-bustool" url)
export FRONTEL_DEMO_DIR=$BUILD/demo
rm -rf "$FRONTEL_DEMO_DIR"
mkdir -p "$FRONTEL_DEMO_DIR/map"
export FRONTEL_CONFIG=$ROOT/config/system.yaml
status=0
"$BIN/frontel-sheriff" "$ROOT/config/procman/demo.cfg" --lone --script demo --exit-when-done --output monitor || status=$?
log=$FRONTEL_DEMO_DIR/demo.lcmlog
echo "--- recorded $(stat -c %s "$log" 2>/dev/null || echo 0) bytes to $log"
echo "    replay it: ./frontel isolated lcm-logplayer --lcm-url='$FRONTEL_LCM_URL' $log"
if [ $status -eq 0 ]; then echo "=== demo done"; else echo "=== demo: the sheriff reported a failure (status $status)"; fi
exit $status
