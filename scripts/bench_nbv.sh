#!/usr/bin/env bash
# The NBV experiment (`./frontel bench nbv`, issue 14): every scenario x
# method x seed run as the demo runs it (frontel-sheriff and
# config/procman/nbv.cfg inside one private network namespace), one run
# folder each, then `frontel-eval compare` over them: nbv.json (every run's
# merged report), nbv.md (the paper's Table III form with the ground-truth
# columns) and nbv.png (ground-truth completeness at 5 mm vs views).
#
#   --scenarios LIST   comma-separated config/tasks names (default scenario1,scenario2)
#   --methods LIST     of srp, rcp, rcv, random, oracle (default srp,rcv,random,oracle)
#   --seeds N          seeds 1..N per combination (default 1)
#   --fast             a 256^3 TSDF volume instead of the paper's 512^3
#   --max-iterations N views per run (default the task's, 10)
#   --out DIR          results folder (default build/bench/nbv); runs in DIR/runs
#   --keep             keep the runs already in DIR/runs that finished (resume a bench)
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
BUILD=${FRONTEL_BUILD_DIR:-$ROOT/build}
[ "${FRONTEL_ISOLATED:-}" = 1 ] || { echo "bench nbv: run it as ./frontel bench nbv (inside a private network namespace)" >&2; exit 1; }

scenarios=scenario1,scenario2
methods=srp,rcv,random,oracle
seeds=1
fast=()
max_iterations=()
out=$BUILD/bench/nbv
keep=0
while [ $# -gt 0 ]; do
  case $1 in
    --scenarios) scenarios=$2; shift 2 ;;
    --methods) methods=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --fast) fast=(--fast); shift ;;
    --max-iterations) max_iterations=(--max-iterations "$2"); shift 2 ;;
    --out) out=$2; shift 2 ;;
    --keep) keep=1; shift ;;
    *) echo "bench nbv: unknown option $1 (--scenarios, --methods, --seeds, --fast, --max-iterations, --out, --keep)" >&2; exit 2 ;;
  esac
done
case $seeds in ''|*[!0-9]*|0) echo "bench nbv: --seeds must be a positive integer" >&2; exit 2 ;; esac
IFS=, read -r -a scenario_list <<< "$scenarios"
IFS=, read -r -a method_list <<< "$methods"
for m in "${method_list[@]}"; do
  case $m in srp|rcp|rcv|random|oracle) ;; *) echo "bench nbv: unknown method '$m'" >&2; exit 2 ;; esac
done
for s in "${scenario_list[@]}"; do
  [ -f "$ROOT/config/tasks/$s.yaml" ] || { echo "bench nbv: no task config/tasks/$s.yaml" >&2; exit 2; }
done

# A run counts once it has the executive's report and frontel-eval's figures.
finished() { ls "$1"/reports/*/report.json > /dev/null 2>&1 && [ -f "$1/eval/eval.json" ]; }

mkdir -p "$out/runs"
runs=()
failed=0
start=$(date +%s)
for s in "${scenario_list[@]}"; do
  for m in "${method_list[@]}"; do
    for seed in $(seq 1 "$seeds"); do
      run=$out/runs/$s-$m-s$seed
      if [ $keep = 1 ] && finished "$run"; then
        echo "=== bench nbv: keeping $run"
      else
        echo "=== bench nbv: $s $m seed $seed -> $run"
        if ! "$ROOT/scripts/demo.sh" --scenario "$s" --method "$m" --seed "$seed" --run-dir "$run" \
             "${fast[@]}" "${max_iterations[@]}" > "$out/runs/$s-$m-s$seed.log" 2>&1; then
          echo "    failed: see $out/runs/$s-$m-s$seed.log"
          failed=$((failed + 1))
        fi
        tail -n 4 "$out/runs/$s-$m-s$seed.log" | sed 's/^/    /'
      fi
      if finished "$run"; then runs+=("$run"); fi
    done
  done
done
[ ${#runs[@]} -gt 0 ] || { echo "bench nbv: no run produced its report and figures" >&2; exit 1; }
"$BUILD/bin/frontel-eval" compare "${runs[@]}" --out "$out"
echo "bench nbv: ${#runs[@]} runs ($failed failed) in $(( $(date +%s) - start )) s; $(nproc) cores; options: scenarios=$scenarios methods=$methods seeds=$seeds ${fast[*]} ${max_iterations[*]}"
echo "bench nbv: results in $out/nbv.json, nbv.md, nbv.png"
[ $failed -eq 0 ]
