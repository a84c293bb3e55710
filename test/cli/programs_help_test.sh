#!/usr/bin/env bash
# Every frontel program answers --help and -h with its usage on stdout and
# exit 0, and refuses an unknown option or command with exit 2 (the usage on
# stderr for an option), all without touching the bus.
#
#   test/cli/programs_help_test.sh BIN_DIR
#
# "Touching the bus" is seen directly: LCM_DEFAULT_URL points at LCM's file
# provider, which creates its log file the moment a program opens an LCM
# instance; the file must never appear.
set -uo pipefail

bin_dir=${1:?usage: programs_help_test.sh BIN_DIR}
# The programs the issue tracker and the README name; each must be built.
required=(frontel-sensor frontel-tsdf frontel-map frontel-scorer frontel-executive frontel-bustool
          frontel-deputy frontel-sheriff frontel-scene-gen frontel-camera)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export LCM_DEFAULT_URL="file://$work/bus.lcmlog?mode=w"

failures=0 checked=0
fail() {
  echo "FAIL $*"
  failures=$((failures + 1))
}

for name in "${required[@]}"; do
  [ -x "$bin_dir/$name" ] || fail "$name: not built in $bin_dir"
done

# One run: PROGRAM ARGS...; leaves rc, out, err; fails if the bus was opened.
run() {
  local program=$1
  shift
  rm -f "$work/bus.lcmlog"
  timeout 20 "$program" "$@" >"$work/out" 2>"$work/err" </dev/null
  rc=$?
  out=$(cat "$work/out")
  err=$(cat "$work/err")
  [ $rc -ne 124 ] || fail "$(basename "$program") $*: still running after 20 s"
  [ ! -e "$work/bus.lcmlog" ] || fail "$(basename "$program") $*: opened the bus"
}

for program in "$bin_dir"/frontel-*; do
  [ -x "$program" ] || continue
  name=$(basename "$program")
  checked=$((checked + 1))
  for flag in --help -h; do
    run "$program" "$flag"
    [ $rc -eq 0 ] || fail "$name $flag: exit $rc, expected 0 ($err)"
    [[ $out == "usage: $name"* ]] || fail "$name $flag: stdout does not start with 'usage: $name': $out"
    [ -z "$err" ] || fail "$name $flag: wrote to stderr: $err"
  done
  run "$program" --no-such-option
  [ $rc -eq 2 ] || fail "$name --no-such-option: exit $rc, expected 2"
  [[ $err == *"--no-such-option"* && $err == *"usage: $name"* ]] ||
    fail "$name --no-such-option: stderr names neither the option nor the usage: $err"
  run "$program" no-such-command
  [ $rc -eq 2 ] || fail "$name no-such-command: exit $rc, expected 2"
  [[ $err == *"no-such-command"* ]] || fail "$name no-such-command: stderr does not name it: $err"
done

echo "programs_help_test: $checked programs checked, $failures failures"
[ "$checked" -ge "${#required[@]}" ] || fail "only $checked programs found in $bin_dir"
[ "$failures" -eq 0 ]
