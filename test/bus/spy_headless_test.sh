#!/usr/bin/env bash
# lcm-spy, started by `frontel spy`, runs headless under Xvfb inside the
# private namespace: it finds all our types, opens its window and shows
# frontel-bustool's heartbeats. Leaves a screenshot in $1 (a folder).
#   spy_headless_test.sh OUT_DIR   (run through scripts/isolated.sh)
set -euo pipefail
ROOT=${FRONTEL_SOURCE_DIR:?}
BUILD=${FRONTEL_BINARY_DIR:?}
OUT=${1:?output folder}
mkdir -p "$OUT"
[ "${FRONTEL_ISOLATED:-}" = 1 ] || { echo "spy test refused to run: not inside frontel isolated"; exit 1; }

# Xvfb picks a free display itself and writes its number once it accepts
# connections (-displayfd): a fixed or random number can be taken by another
# server, and a fixed wait is too short on a loaded host.
: >"$OUT/display"
Xvfb -displayfd 3 -screen 0 1024x768x24 -nolisten tcp 3>"$OUT/display" >"$OUT/xvfb.log" 2>&1 &
xvfb=$!
echo_pid=""
spy=""
cleanup() { kill $spy $echo_pid $xvfb 2>/dev/null || true; wait 2>/dev/null || true; }
trap cleanup EXIT
for _ in $(seq 300); do
  [ -s "$OUT/display" ] && break
  kill -0 $xvfb 2>/dev/null || { cat "$OUT/xvfb.log"; echo "FAIL: Xvfb exited before it took a display"; exit 1; }
  sleep 0.1
done
[ -s "$OUT/display" ] || { cat "$OUT/xvfb.log"; echo "FAIL: Xvfb took no display within 30 s"; exit 1; }
export DISPLAY=:$(tr -dc 0-9 <"$OUT/display")
xwininfo -root >/dev/null || { cat "$OUT/xvfb.log"; echo "FAIL: Xvfb at $DISPLAY takes no connection"; exit 1; }

"$BUILD/bin/frontel-bustool" echo --for 30 >"$OUT/echo.log" 2>&1 &
echo_pid=$!
FRONTEL_BUILD_DIR=$BUILD "$ROOT/frontel" spy >"$OUT/spy.log" 2>&1 &
spy=$!

expected=$(find "$ROOT/lcmtypes" -name '*.lcm' | wc -l)  # every package's types
ok=""
# lcm-spy is a JVM: on a loaded host it takes far longer than its 2-3 s here.
for _ in $(seq 600); do
  if xwininfo -root -tree 2>/dev/null | grep -q '"LCM Spy"' && grep -q "Found $expected LCM types" "$OUT/spy.log"; then
    ok=1
    break
  fi
  kill -0 $spy 2>/dev/null || break
  sleep 0.1
done
sleep 3  # a few heartbeats into the table
/usr/bin/xwd -root -silent | /usr/bin/convert xwd:- "png:$OUT/lcm-spy.png" || true
cat "$OUT/spy.log"
if [ -z "$ok" ]; then echo "FAIL: lcm-spy did not open its window with $expected types"; exit 1; fi
if grep -qi "exception" "$OUT/spy.log"; then echo "FAIL: lcm-spy threw"; exit 1; fi
kill -0 $spy || { echo "FAIL: lcm-spy exited"; exit 1; }
echo "lcm-spy headless: window open, $expected types found, screenshot $OUT/lcm-spy.png"
echo "1 passed, 0 failed"
