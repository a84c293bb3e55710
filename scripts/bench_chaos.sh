#!/usr/bin/env bash
# The chaos run (`./frontel bench chaos`, issue 15 item 4): the simulated NBV
# task through frontel-sheriff (config/procman/chaos.cfg: every service and
# the executive under auto_respawn) inside the private network namespace,
# with an nftables rule dropping a random PERCENT of the UDP datagrams on
# loopback (every channel: `numgen random`), and every service killed with
# SIGKILL once at a seeded random moment (one per slot of the kill window, in
# a seeded order), the deputy respawning each. Before it, the same task and
# seed without faults (the clean run, same process set) gives
# clean_completeness and the length of the run the kills are spread over.
#
#   --loss PERCENT     datagrams dropped, 0-99 (default 10)
#   --seed N           the kill moments and order, and the task's seed (default 1)
#   --scenario S       config/tasks/S.yaml (default scenario1), or
#   --task FILE        a task file (its scene: config/scenes/SCENE.yaml)
#   --config FILE      the system configuration (default config/system.yaml)
#   --method M         srp, rcp, rcv, random, oracle (default the task's)
#   --fast             a 256^3 TSDF volume instead of the paper's 512^3
#   --max-iterations N views (default the task's)
#   --kill LIST        the commands killed (default sim,sensor,tsdf,map,scorer,executive)
#   --no-clean         no clean run (clean_completeness null); needs --kill-window
#   --keep-clean       reuse DIR/clean from an earlier bench if it completed
#                      (same seed and options: the faults change nothing of it)
#   --kill-window S    spread the kills over [5 %, 85 %] of S seconds (default:
#                      of the clean run's wall time)
#   --timeout S        give up a run after S s (default 14400)
#   --run-dir DIR      runs in DIR/clean and DIR/chaos (default build/bench/chaos)
#   --out FILE         the results (default DIR/chaos.json)
#
# JSON keys: completed, views, completeness (frontel-eval's ground-truth
# completeness at 5 mm after the last view, 0-1), clean_completeness,
# completeness_drop_points, contacts, deltas_lost, replicas_equal, restarts
# (per command), kills, loss_percent, loss_measured_percent, wall_s,
# clean_wall_s, machine, and the details they come from (docs/bench/chaos.md).
# Exit status 0 when the chaos run completed with 0 contacts, 0 deltas lost
# and equal replicas.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${FRONTEL_BUILD_DIR:-$ROOT/build}
BIN=$BUILD/bin
[ "${FRONTEL_ISOLATED:-}" = 1 ] || { echo "bench chaos: run it as ./frontel bench chaos (inside a private network namespace)" >&2; exit 1; }

loss=10
seed=1
task=$ROOT/config/tasks/scenario1.yaml
system=$ROOT/config/system.yaml
method=
fast=0
max_iterations=
kill_list=sim,sensor,tsdf,map,scorer,executive
clean=1
keep_clean=0
window=
timeout=14400
run_root=$BUILD/bench/chaos
out=
while [ $# -gt 0 ]; do
  case $1 in
    --loss) loss=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --scenario) task=$ROOT/config/tasks/$2.yaml; shift 2 ;;
    --task) task=$2; shift 2 ;;
    --config) system=$2; shift 2 ;;
    --method) method=$2; shift 2 ;;
    --fast) fast=1; shift ;;
    --max-iterations) max_iterations=$2; shift 2 ;;
    --kill) kill_list=$2; shift 2 ;;
    --no-clean) clean=0; shift ;;
    --keep-clean) keep_clean=1; shift ;;
    --kill-window) window=$2; shift 2 ;;
    --timeout) timeout=$2; shift 2 ;;
    --run-dir) run_root=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "bench chaos: unknown option $1 (--loss, --seed, --scenario, --task, --config, --method, --fast, --max-iterations, --kill, --no-clean, --keep-clean, --kill-window, --timeout, --run-dir, --out)" >&2; exit 2 ;;
  esac
done
[[ $loss =~ ^[0-9]+$ ]] && [ "$loss" -lt 100 ] || { echo "bench chaos: --loss must be an integer percent in 0..99" >&2; exit 2; }
[[ $seed =~ ^[0-9]+$ ]] || { echo "bench chaos: --seed must be a non-negative integer" >&2; exit 2; }
[[ $timeout =~ ^[1-9][0-9]*$ ]] || { echo "bench chaos: --timeout must be a positive integer (s)" >&2; exit 2; }
[ -z "$window" ] || [[ $window =~ ^[1-9][0-9]*$ ]] || { echo "bench chaos: --kill-window must be a positive integer (s)" >&2; exit 2; }
[ $clean = 1 ] || [ -n "$window" ] || { echo "bench chaos: --no-clean needs --kill-window S" >&2; exit 2; }
[ -f "$task" ] || { echo "bench chaos: no task file $task" >&2; exit 2; }
IFS=, read -r -a kills <<< "$kill_list"
for k in "${kills[@]}"; do
  case $k in sim|sensor|tsdf|map|scorer|executive) ;; *) echo "bench chaos: --kill: unknown command '$k' (sim, sensor, tsdf, map, scorer, executive)" >&2; exit 2 ;; esac
done
command -v jq > /dev/null || { echo "bench chaos: needs jq (./frontel setup)" >&2; exit 2; }
command -v nft > /dev/null || { echo "bench chaos: needs nft (./frontel setup)" >&2; exit 2; }
out=${out:-$run_root/chaos.json}
mkdir -p "$run_root" "$(dirname "$out")"
# shellcheck source=run_folder.sh
. "$ROOT/scripts/run_folder.sh"

# On input: a datagram dropped there is lost for every receiver alike and
# silently (a drop on output would fail the sender's sendto with EPERM).
NFT_TABLE=frontel_chaos
loss_on() {
  nft delete table inet $NFT_TABLE 2> /dev/null || true
  nft -f - <<NFT
table inet $NFT_TABLE {
  chain in {
    type filter hook input priority 0; policy accept;
    iif "lo" meta l4proto udp counter
    iif "lo" meta l4proto udp numgen random mod 100 < $1 counter drop
  }
}
NFT
}
loss_off() { nft delete table inet $NFT_TABLE 2> /dev/null || true; }
# "total dropped" datagrams of the rules above.
loss_counts() {
  nft list table inet $NFT_TABLE 2> /dev/null | sed -n 's/.*counter packets \([0-9]*\).*/\1/p' | tr '\n' ' '
}

# The pid of a command of the process set: below the sheriff (its embedded
# deputy) and the command's shepherd, matched on the program and its first
# argument; empty when it is not running.
command_pid() {
  local want=$1 shepherd pid argv0 argv1
  for shepherd in $(pgrep -P "$sheriff_pid" || true); do
    for pid in $(pgrep -P "$shepherd" || true); do
      { IFS= read -r -d '' argv0 && IFS= read -r -d '' argv1 || true; } < "/proc/$pid/cmdline" 2> /dev/null || continue
      case "$want:${argv0##*/}" in
        sim:frontel-sim|sensor:frontel-sensor|tsdf:frontel-tsdf|map:frontel-map|executive:frontel-executive) echo "$pid"; return ;;
        scorer:frontel-scorer) if [ "${argv1:-}" != report-renders ]; then echo "$pid"; return; fi ;;
      esac
    done
  done
  return 0
}

finished() { jq -e -s 'any(.[]; .finished == true)' "$1"/state/*.json > /dev/null 2>&1; }

# After the task: wait (at most 60 s) until the monitor shows the last
# heartbeats of every replica at the map server's version and digest and no
# delta unconfirmed by frontel-tsdf, heard after `since` (µs), then keep
# that view of the bus as monitor_end.json.
settle() {
  local dir=$1 since=$2 deadline=$(( $(date +%s) + 60 ))
  while [ "$(date +%s)" -lt "$deadline" ]; do
    if jq -e --argjson since "$since" '
        def latest(p): [.instances[] | select(.process == p)] | max_by(.last_utime);
        latest("frontel-map") as $map | latest("frontel-tsdf") as $tsdf
        | [.instances[] | select((.process == "frontel-scorer" or .process == "frontel-scorer-renders") and .last_utime > $map.last_utime - 3000000)] as $replicas
        | $map.last_utime > $since and $tsdf.last_utime > $since
          and ($replicas | length) >= 1
          and all($replicas[]; .last_utime > $since and .counters.map_digest == $map.counters.map_digest
                               and .counters.map_version == $map.counters.map_version)
          and $tsdf.counters.deltas_unconfirmed == 0' "$dir/monitor.json" > /dev/null 2>&1; then
      cp "$dir/monitor.json" "$dir/monitor_end.json"
      return 0
    fi
    sleep 1
  done
  cp "$dir/monitor.json" "$dir/monitor_end.json" 2> /dev/null || true
  return 1
}

# run_task MODE DIR: the task through the sheriff; MODE chaos adds the loss
# and the kills. Leaves DIR/result.json with what the bench reads back.
run_task() {
  local mode=$1 dir=$2
  frontel_prepare_run "$task" "$method" "$dir" "$fast" "$max_iterations" "$seed" "$system" ||
    { echo "bench chaos: cannot prepare $dir" >&2; exit 2; }
  mkdir -p "$dir/sim" "$dir/logs"
  # Each process's own log, complete (sheriff.log has what PM_OUTPUT brought
  # over the lossy bus): DIR/logs/<process>-<pid>.log.
  export FRONTEL_LOG_DIR=$dir/logs
  "$BIN/frontel-bustool" monitor --config "$FRONTEL_CONFIG" --json "$dir/monitor.json" > "$dir/monitor.log" 2>&1 &
  local monitor_pid=$!
  local -a kill_at=() kill_name=() kill_pid=() kill_t=() respawn_s=()
  if [ "$mode" = chaos ]; then
    loss_on "$loss"
    # One kill per slot of [5 %, 85 %] of the window, in a seeded order.
    RANDOM=$seed
    local -a order=("${kills[@]}")
    local i j tmp n=${#kills[@]}
    for (( i = n - 1; i > 0; i-- )); do
      j=$(( RANDOM % (i + 1) )); tmp=${order[i]}; order[i]=${order[j]}; order[j]=$tmp
    done
    for (( i = 0; i < n; i++ )); do
      kill_name[i]=${order[i]}
      # ms from the start: 5 % + (i + u) * 80 % / n of the window, u in [0, 1)
      kill_at[i]=$(( window * 50 + (i * 32768 + RANDOM) * window * 800 / (n * 32768) ))
      kill_pid[i]=0
      respawn_s[i]=null
    done
  fi
  sheriff_pid=
  "$BIN/frontel-sheriff" "$ROOT/config/procman/chaos.cfg" --lone --script start --no-table --output all \
    > "$dir/sheriff.log" 2>&1 &
  sheriff_pid=$!
  local start_ms now_ms elapsed_ms done=0 timed_out=0
  start_ms=$(date +%s%3N)
  while :; do
    now_ms=$(date +%s%3N)
    elapsed_ms=$(( now_ms - start_ms ))
    if finished "$dir"; then done=1; break; fi
    if ! kill -0 "$sheriff_pid" 2> /dev/null; then echo "bench chaos: the sheriff ended early (see $dir/sheriff.log)" >&2; break; fi
    if [ $elapsed_ms -gt $(( timeout * 1000 )) ]; then timed_out=1; echo "bench chaos: $mode run timed out after $timeout s" >&2; break; fi
    for (( i = 0; i < ${#kill_name[@]}; i++ )); do
      if [ "${kill_pid[i]}" = 0 ] && [ $elapsed_ms -ge "${kill_at[i]}" ]; then
        local pid
        pid=$(command_pid "${kill_name[i]}")
        if [ -n "$pid" ] && kill -KILL "$pid" 2> /dev/null; then
          kill_pid[i]=$pid
          kill_t[i]=$elapsed_ms
          echo "bench chaos: t=$(( elapsed_ms / 1000 )) s: kill -9 ${kill_name[i]} (pid $pid)"
        fi
      elif [ "${kill_pid[i]}" != 0 ] && [ "${respawn_s[i]}" = null ]; then
        local pid
        pid=$(command_pid "${kill_name[i]}")
        if [ -n "$pid" ] && [ "$pid" != "${kill_pid[i]}" ]; then
          respawn_s[i]=$(awk -v a="${kill_t[i]}" -v b=$elapsed_ms 'BEGIN { printf "%.1f", (b - a) / 1000 }')
        fi
      fi
    done
    sleep 0.5
  done
  local wall_ms=$(( $(date +%s%3N) - start_ms ))
  local settled=false
  if [ $done = 1 ] && settle "$dir" $(( ( $(date +%s%3N) ) * 1000 )); then settled=true; fi
  local counts=""
  if [ "$mode" = chaos ]; then counts=$(loss_counts); fi
  kill -TERM "$sheriff_pid" 2> /dev/null || true
  wait "$sheriff_pid" 2> /dev/null || true
  loss_off
  kill -TERM "$monitor_pid" 2> /dev/null || true
  wait "$monitor_pid" 2> /dev/null || true
  [ -f "$dir/monitor_end.json" ] || cp "$dir/monitor.json" "$dir/monitor_end.json" 2> /dev/null || echo '{"instances": [], "commands": {}}' > "$dir/monitor_end.json"

  local kills_json="[]"
  for (( i = 0; i < ${#kill_name[@]}; i++ )); do
    kills_json=$(jq -c --arg name "${kill_name[i]}" --argjson at "${kill_at[i]}" --argjson pid "${kill_pid[i]}" \
      --argjson t "${kill_t[i]:-null}" --argjson respawn "${respawn_s[i]}" \
      '. + [{command: $name, planned_s: ($at / 1000), killed_at_s: (if $t == null then null else $t / 1000 end),
             pid: (if $pid == 0 then null else $pid end), respawned_after_s: $respawn}]' <<< "$kills_json")
  done
  local report eval_file
  report=$(ls "$dir"/reports/*/report.json 2> /dev/null | tail -1 || true)
  eval_file=$dir/eval/eval.json
  [ -n "$report" ] || report=/dev/null
  [ -f "$eval_file" ] || eval_file=/dev/null
  jq -n --slurpfile report <(cat "$report") --slurpfile eval <(cat "$eval_file") --slurpfile mon "$dir/monitor.json" \
    --slurpfile last "$dir/monitor_end.json" --argjson done $done --argjson timed_out $timed_out \
    --argjson wall_ms $wall_ms --argjson kills "$kills_json" --argjson settled $settled --arg counts "$counts" '
    def latest(p): [$last[0].instances[] | select(.process == p)] | max_by(.last_utime);
    ($report[0] // {}) as $r | ($eval[0] // {}) as $e | $mon[0] as $m
    | latest("frontel-map") as $map
    | [$last[0].instances[] | select((.process == "frontel-scorer" or .process == "frontel-scorer-renders") and $map != null
                                   and .last_utime > $map.last_utime - 3000000)] as $replicas
    | ($counts | split(" ") | map(select(. != "") | tonumber)) as $c
    | {
        completed: ($done == 1 and $timed_out == 0 and ($r.finished // false)),
        views: (($r.per_iteration // []) | length),
        stop_reason: ($r.stop_reason // null),
        completeness: (($e.per_view // []) | last | .completeness_gt_5mm // null),
        completeness_gt_20mm: (($e.per_view // []) | last | .completeness_gt_20mm // null),
        completeness_paper: (($e.per_view // []) | last | .completeness_paper // null),
        contacts_executive: ($r.contacts // null),
        contacts_sim: ([$m.instances[] | select(.process == "frontel-sim") | .counters.contacts // 0] | add // 0),
        deltas_abandoned: ([$m.instances[] | select(.process == "frontel-tsdf") | .counters.deltas_abandoned // 0] | add // 0),
        deltas_unconfirmed_at_end: (latest("frontel-tsdf") | .counters.deltas_unconfirmed // null),
        deltas_expired_map: ([$m.instances[] | select(.process == "frontel-map") | .counters.deltas_expired // 0] | add // 0),
        replicas_equal: ($settled and ($replicas | length) >= 1
                         and all($replicas[]; .counters.map_digest == $map.counters.map_digest
                                              and .counters.map_version == $map.counters.map_version)),
        map_version: ($map.counters.map_version // null),
        replicas: [$replicas[] | {instance, map_version: .counters.map_version, map_digest: .counters.map_digest}],
        map_digest: ($map.counters.map_digest // null),
        restarts: ($m.commands | with_entries(.key |= sub("^[^/]*/"; "") | .value = (.value | length) - 1)),
        executive_resumes: ($r.restarts // null),
        kills: $kills,
        datagrams: (if ($c | length) == 2 then {sent: $c[0], dropped: $c[1]} else null end),
        wall_s: ($wall_ms / 1000)
      }
    | .contacts = ([.contacts_executive // 0, .contacts_sim] | max)
    | .deltas_lost = (if .deltas_unconfirmed_at_end == null then null else .deltas_abandoned + .deltas_unconfirmed_at_end end)
    ' > "$dir/result.json"
  echo "bench chaos: $mode run: $(jq -c '{completed, views, completeness, contacts, deltas_lost, replicas_equal, restarts, wall_s}' "$dir/result.json")"
}

machine() {
  local model
  model=$(sed -n 's/^model name\s*: //p' /proc/cpuinfo | head -1)
  echo "${model:-unknown CPU}, $(nproc) hardware threads, $(awk '/^MemTotal:/ { printf "%.0f GiB", $2 / 1048576 }' /proc/meminfo) RAM, Debian $(cat /etc/debian_version 2> /dev/null || echo '?'), load average $(cut -d' ' -f1 /proc/loadavg) at the end"
}

trap loss_off EXIT
start=$(date +%s)
clean_json=null
if [ $clean = 1 ]; then
  if [ $keep_clean = 1 ] && jq -e '.completed' "$run_root/clean/result.json" > /dev/null 2>&1; then
    echo "=== bench chaos: keeping the clean run in $run_root/clean"
  else
    echo "=== bench chaos: clean run (no loss, no kills), seed $seed -> $run_root/clean"
    run_task clean "$run_root/clean"
  fi
  clean_json=$(cat "$run_root/clean/result.json")
  if [ -z "$window" ]; then window=$(jq '.wall_s | floor' <<< "$clean_json"); fi
fi
echo "=== bench chaos: $loss % loss, kill -9 of ${kills[*]} over [5 %, 85 %] of $window s, seed $seed -> $run_root/chaos"
run_task chaos "$run_root/chaos"
jq -n --slurpfile chaos "$run_root/chaos/result.json" --argjson clean "$clean_json" --argjson loss "$loss" \
  --argjson seed "$seed" --argjson window "$window" --arg machine "$(machine)" --arg task "$task" \
  --arg method "$FRONTEL_METHOD" --argjson fast "$fast" --arg started "$(date -u -d @"$start" +%FT%TZ)" '
  $chaos[0] as $x
  | {completed: $x.completed, views: $x.views, completeness: $x.completeness,
     clean_completeness: ($clean.completeness // null),
     completeness_drop_points: (if $clean == null or $x.completeness == null or $clean.completeness == null then null
                                else (($clean.completeness - $x.completeness) * 1000 | round) / 10 end),
     contacts: $x.contacts, deltas_lost: $x.deltas_lost, replicas_equal: $x.replicas_equal,
     restarts: $x.restarts, loss_percent: $loss,
     loss_measured_percent: (if $x.datagrams == null or $x.datagrams.sent == 0 then null
                             else (($x.datagrams.dropped / $x.datagrams.sent) * 1000 | round) / 10 end),
     wall_s: $x.wall_s, clean_wall_s: ($clean.wall_s // null), machine: $machine,
     seed: $seed, task: ($task | sub(".*/"; "")), method: $method, fast: ($fast == 1), kill_window_s: $window,
     started: $started, chaos: $x, clean: $clean}' > "$out"
echo "bench chaos: results in $out"
jq '{completed, views, completeness, clean_completeness, completeness_drop_points, contacts, deltas_lost, replicas_equal, restarts, loss_percent, loss_measured_percent, wall_s, clean_wall_s}' "$out"
jq -e '.completed and .contacts == 0 and .deltas_lost == 0 and .replicas_equal' "$out" > /dev/null
