#!/usr/bin/env bash
# The demo, run by `./frontel demo [--scenario S] [--method M] [--fast]`
# inside a private network namespace: the simulated NBV task (paper Sec. IV)
# launched and supervised through frontel-sheriff with an embedded deputy
# from config/procman/nbv.cfg (frontel-sim, -sensor, -tsdf, -map, -scorer,
# the scorer's render follower, lcm-logger, frontel-eval and
# frontel-executive), then where the report, the renders and the figures are.
#
#   --scenario S   config/tasks/S.yaml (scenario1, scenario2, lab_room; default scenario1)
#   --method M     srp, rcp or rcv (default: the task's, srp); the baselines
#                  random and oracle (frontel-eval scores from the ground truth)
#   --seed N       the task's seed (the random baseline's order)
#   --fast         a 256^3 TSDF volume (5.8 mm voxels) instead of the paper's
#                  512^3 (2.9 mm): about 4x less work per view
#   --max-iterations N
#   --run-dir DIR  the run folder (default build/demo/SCENARIO-METHOD)
#   --record observes|all
#                  what task.lcmlog keeps: every channel (MAP_DELTA included)
#                  but the depth images and the replicas' sync, and the posed
#                  frames of each OBSERVE (observes, default), or everything
#                  but the sync, DEPTH_RAW and DEPTH_FRAME at 30 Hz included
#                  (all: what config/procman/replay.cfg's script replay needs)
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${FRONTEL_BUILD_DIR:-$ROOT/build}
BIN=$BUILD/bin
[ "${FRONTEL_ISOLATED:-}" = 1 ] || { echo "demo: run it as ./frontel demo (inside a private network namespace)" >&2; exit 1; }

scenario=scenario1
method=
fast=0
max_iterations=
seed=
run_dir=
record=observes
while [ $# -gt 0 ]; do
  case $1 in
    --scenario) scenario=$2; shift 2 ;;
    --method) method=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --fast) fast=1; shift ;;
    --max-iterations) max_iterations=$2; shift 2 ;;
    --run-dir) run_dir=$2; shift 2 ;;
    --record) record=$2; shift 2 ;;
    *) echo "demo: unknown option $1 (--scenario S, --method srp|rcp|rcv|random|oracle, --seed N, --fast, --max-iterations N, --run-dir DIR, --record observes|all)" >&2; exit 2 ;;
  esac
done
task=$ROOT/config/tasks/$scenario.yaml
[ -f "$task" ] || { echo "demo: no task $task (scenarios: $(cd "$ROOT/config/tasks" && ls *.yaml | sed 's/.yaml//' | tr '\n' ' '))" >&2; exit 2; }
if [ -z "$method" ]; then method=$(sed -n 's/^method: *\([a-z]*\).*/\1/p' "$task"); method=${method:-srp}; fi
case $method in srp|rcp|rcv|random|oracle) ;; *) echo "demo: --method must be srp, rcp, rcv, random or oracle" >&2; exit 2 ;; esac
if [ -n "$seed" ] && [[ ! $seed =~ ^[0-9]+$ ]]; then echo "demo: --seed must be a non-negative integer" >&2; exit 2; fi
case $record in observes|all) ;; *) echo "demo: --record must be observes or all" >&2; exit 2 ;; esac
export FRONTEL_RECORD=$record
# shellcheck source=run_folder.sh
. "$ROOT/scripts/run_folder.sh"
frontel_prepare_run "$task" "$method" "${run_dir:-$BUILD/demo/$scenario-$method}" "$fast" "$max_iterations" "$seed" ||
  { echo "demo: cannot prepare the run (above)" >&2; exit 2; }

echo "=== frontel demo: $scenario with ${method^^} (task $FRONTEL_TASK, scene $FRONTEL_SCENE$([ $fast = 1 ] && echo ', 256^3 volume'))"
echo "    processes: config/procman/nbv.cfg through frontel-sheriff; run folder $FRONTEL_RUN_DIR"
start=$(date +%s)
status=0
"$BIN/frontel-sheriff" "$ROOT/config/procman/nbv.cfg" --lone --script task --exit-when-done --script-timeout 14400 \
  --output executive --output-dir "$FRONTEL_RUN_DIR/logs" --no-table || status=$?
end=$(date +%s)
report=$(ls -d "$FRONTEL_RUN_DIR"/reports/*/ 2>/dev/null | tail -1)
log_size=$(du -m "$FRONTEL_RUN_DIR/task.lcmlog" 2>/dev/null | cut -f1)
if [ "$record" = all ]; then
  echo "--- demo wall time $((end - start)) s; bus log (every channel but the replicas' sync, ${log_size:-?} MB) $FRONTEL_RUN_DIR/task.lcmlog"
else
  echo "--- demo wall time $((end - start)) s; bus log (no depth images but the OBSERVEs' frames, ${log_size:-?} MB) $FRONTEL_RUN_DIR/task.lcmlog"
fi
echo "    replay it: README \"Logging and replay\" (config/procman/replay.cfg; offline: frontel-tsdf fuse $FRONTEL_RUN_DIR/task.lcmlog --out DIR)"
if [ -n "$report" ]; then
  echo "--- report: ${report}report.md (report.json, unknown_voxels.png)"
fi
if [ -f "$FRONTEL_RUN_DIR/renders/renders.md" ]; then
  echo "--- renders: $FRONTEL_RUN_DIR/renders/renders.md (map_<i>.png after each view, view_<i>_oij.png of each chosen view)"
fi
if [ -f "$FRONTEL_RUN_DIR/eval/eval.md" ]; then
  echo "--- reconstruction figures: $FRONTEL_RUN_DIR/eval/eval.md (eval.json; offline: frontel-eval offline $FRONTEL_RUN_DIR/eval/eval_input.lcmlog)"
fi
if [ -f "$FRONTEL_RUN_DIR/logs/tsdf.log" ] &&
  "$ROOT/scripts/frame_cycles.sh" "$FRONTEL_RUN_DIR" > "$FRONTEL_RUN_DIR/frame_cycles.md" 2>/dev/null; then
  echo "--- tsdf frames per view (moving / at rest): $(tail -1 "$FRONTEL_RUN_DIR/frame_cycles.md") ($FRONTEL_RUN_DIR/frame_cycles.md)"
fi
echo "    every process's output: $FRONTEL_RUN_DIR/logs/<command>.log"
if [ $status -eq 0 ]; then echo "=== demo done"; else echo "=== demo: the sheriff reported a failure (status $status)"; fi
exit $status
