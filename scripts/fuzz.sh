#!/usr/bin/env bash
# `./frontel bench fuzz [--seconds N] [--runs N] [--only NAME[,NAME...]] [--out FILE]`:
# builds the libFuzzer targets of test/fuzz with clang (ASan + UBSan +
# libFuzzer) into build-fuzz/, runs each for N seconds (default 60; with
# --runs, until N executions or the seconds, whichever comes first) from its
# seeds and what earlier runs found, and writes per target: execs, execs_per_s, coverage
# (libFuzzer's cov and ft), corpus size, crashes (count and artifact paths),
# seconds, peak RSS. Niced, at most 2 build jobs: the machine is shared.
set -euo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
DIR=${FRONTEL_FUZZ_BUILD_DIR:-$ROOT/build-fuzz}
seconds=60 runs="" only="" out=""
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=${2:?--seconds needs a number}; shift 2 ;;
    --seconds=*) seconds=${1#--seconds=}; shift ;;
    --runs) runs=${2:?--runs needs a number}; shift 2 ;;
    --runs=*) runs=${1#--runs=}; shift ;;
    --only) only=${2:?--only needs a target name}; shift 2 ;;
    --only=*) only=${1#--only=}; shift ;;
    --out) out=${2:?--out needs a file}; shift 2 ;;
    --out=*) out=${1#--out=}; shift ;;
    *) echo "usage: frontel bench fuzz [--seconds N] [--runs N] [--only NAME[,NAME...]] [--out FILE]" >&2; exit 2 ;;
  esac
done
positive() { [[ $2 =~ ^[0-9]+$ ]] && [ "$2" -gt 0 ] || { echo "fuzz: $1 wants a positive integer" >&2; exit 2; }; }
positive --seconds "$seconds"
[ -z "$runs" ] || positive --runs "$runs"
out=${out:-$DIR/fuzz.json}
command -v clang++ >/dev/null || { echo "fuzz: no clang++ (scripts/setup.sh installs it)" >&2; exit 2; }

export CCACHE_BASEDIR="$ROOT"
if [ ! -f "$DIR/CMakeCache.txt" ]; then
  CXX=clang++ nice -n 15 cmake -S "$ROOT" -B "$DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DFRONTEL_SANITIZE='address;undefined' -DFRONTEL_BUILD_FUZZERS=ON \
    -DFRONTEL_BUILD_TESTS=OFF -DFRONTEL_BUILD_BENCHMARKS=OFF -DFRONTEL_WITH_GL=OFF
fi
jobs=$(nproc)
[ "$jobs" -le 2 ] || jobs=2
nice -n 15 cmake --build "$DIR" -j "$jobs" --target frontel_fuzzers

mapfile -t targets < <(cd "$DIR/bin" && ls fuzz_* | sort)
if [ -n "$only" ]; then  # one name or several, comma-separated
  IFS=, read -ra names <<<"$only"
  targets=()
  for n in "${names[@]}"; do targets+=("fuzz_$n"); done
fi
machine="$(nproc)-core $(uname -m), $(awk -F': ' '/model name/ { print $2; exit }' /proc/cpuinfo)"
results=()
for t in "${targets[@]}"; do
  bin="$DIR/bin/$t"
  [ -x "$bin" ] || { echo "fuzz: no target $t in $DIR/bin" >&2; exit 2; }
  name=${t#fuzz_}
  corpus="$DIR/fuzz/corpus/$name" artifacts="$DIR/fuzz/artifacts/$name" log="$DIR/fuzz/$name.log"
  mkdir -p "$corpus" "$artifacts"
  if ! FRONTEL_FUZZ_WRITE_SEEDS="$corpus" FRONTEL_SOURCE_DIR="$ROOT" "$bin" >"$log" 2>&1; then
    cat "$log" >&2
    echo "fuzz: $t could not write its seeds (above)" >&2
    exit 1
  fi
  dirs=("$corpus")
  [ -d "$ROOT/test/fuzz/corpus/$name" ] && dirs+=("$ROOT/test/fuzz/corpus/$name")
  marker="$DIR/fuzz/.start-$name"
  touch "$marker"
  echo "fuzz: $name for ${seconds} s ($(ls "$corpus" | wc -l) inputs in its corpus)"
  start=$(date +%s%N)
  # A finding ends the run with a non-zero status; it is counted below.
  FRONTEL_SOURCE_DIR="$ROOT" ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1} \
    UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1} \
    "$bin" -max_total_time="$seconds" ${runs:+-runs="$runs"} -print_final_stats=1 -artifact_prefix="$artifacts/" \
    -timeout=10 -rss_limit_mb=2048 "${dirs[@]}" >"$log" 2>&1 || true
  wall=$(awk -v ns=$(( $(date +%s%N) - start )) 'BEGIN { printf "%.1f", ns / 1e9 }')
  stat() { sed -n "s/^stat::$1: *\([0-9]*\).*/\1/p" "$log" | tail -1; }
  execs=$(stat number_of_executed_units) rate=$(stat average_exec_per_sec) rss=$(stat peak_rss_mb)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  ft=$(grep -o 'ft: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  # What libFuzzer wrote this run: crash-*, leak-*, timeout-*, oom-*.
  mapfile -t found < <(find "$artifacts" -type f -newer "$marker" | sort)
  rm -f "$marker"
  crashes=${#found[@]}
  paths=""
  for f in "${found[@]}"; do paths+="${paths:+, }\"$f\""; done
  echo "fuzz: $name: ${execs:-0} execs (${rate:-0}/s), cov ${cov:-0}, ft ${ft:-0}, $crashes new crash(es); log $log"
  results+=("    {\"target\": \"$name\", \"execs\": ${execs:-0}, \"execs_per_s\": ${rate:-0}, \"cov\": ${cov:-0}, \"ft\": ${ft:-0}, \"corpus\": $(ls "$corpus" | wc -l), \"crashes\": $crashes, \"artifacts\": [$paths], \"seconds\": $wall, \"peak_rss_mb\": ${rss:-0}, \"log\": \"$log\"}")
done

mkdir -p "$(dirname "$out")"
{
  echo "{"
  echo "  \"machine\": \"$machine\","
  echo "  \"date\": \"$(date -u +%Y-%m-%dT%H:%M:%SZ)\","
  echo "  \"seconds_per_target\": $seconds,"
  echo "  \"runs_per_target\": ${runs:-null},"
  echo "  \"build\": \"clang $(clang++ -dumpversion), -fsanitize=fuzzer,address,undefined, RelWithDebInfo\","
  echo "  \"targets\": ["
  for i in "${!results[@]}"; do
    [ "$i" -gt 0 ] && echo ","
    printf '%s' "${results[$i]}"
  done
  echo
  echo "  ]"
  echo "}"
} >"$out"
echo "frontel bench fuzz: results in $out"
